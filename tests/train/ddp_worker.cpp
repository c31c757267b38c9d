// One rank of the data-parallel test: ddp_worker DATASET OUT. The rendezvous comes from MASTER_ADDR,
// MASTER_PORT, RANK and WORLD_SIZE as torchrun sets them.
#include <iostream>

#include "r2s2/train/trainer.h"
#include "train_test_util.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: r2s2_train_ddp_worker DATASET OUT\n";
    return 2;
  }
  try {
    r2s2::train::TrainOptions o;
    o.dataset_dir = argv[1];
    o.out_dir = argv[2];
    o.config = r2s2::test::ddp_config();
    o.quiet = true;
    o.every_rank_writes = true;
    r2s2::train::train_model(o);
  } catch (const std::exception& e) {
    std::cerr << "ddp worker: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
