// `r2s2 export-weights`: a checkpoint's model weights as a torch.load-able {name: tensor} dict.
// `r2s2 export-model`: the checkpoint without its optimizer state, the inference form models/ ships.
// `r2s2 upgrade-checkpoint`: a version-1 checkpoint rewritten with the checksum the current version carries.
#include <iostream>

#include "command.h"
#include "r2s2/train/checkpoint.h"

namespace r2s2::tools {
namespace {

void add_export(CLI::App& app) {
  auto* cmd = app.add_subcommand("export-weights", "Write a checkpoint's weights for PyTorch (torch.load)");
  auto model = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  cmd->add_option("--model", *model, "Checkpoint")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", *out, "Output file (.pt)")->required();
  cmd->callback([model, out] {
    train::export_weights(*model, *out);
    const train::CheckpointInfo info = train::read_checkpoint_info(*model);
    std::cout << *out << ": " << info.parameters << " parameters; load in Python with torch.load (docs/training.md)\n";
  });
}

void add_export_model(CLI::App& app) {
  auto* cmd = app.add_subcommand("export-model",
                                 "Write a checkpoint without its optimizer state (for eval, infer, resolution, --init)");
  auto model = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  cmd->add_option("--model", *model, "Checkpoint")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", *out, "Output checkpoint (.pt)")->required();
  cmd->callback([model, out] {
    train::export_model(*model, *out);
    const train::CheckpointInfo info = train::read_checkpoint_info(*out);
    std::cout << *out << ": " << info.parameters << " parameters, epoch " << info.epoch << ", radar "
              << info.radar.name << "\n";
  });
}

void add_upgrade(CLI::App& app) {
  auto* cmd = app.add_subcommand("upgrade-checkpoint",
                                 "Rewrite a version-1 checkpoint (no checksum) as the current version, with a checksum");
  auto model = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  cmd->add_option("--model", *model, "Checkpoint you trust (version 1 carries nothing to verify)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", *out, "Output checkpoint (.pt); may equal --model")->required();
  cmd->callback([model, out] {
    train::upgrade_checkpoint(*model, *out);
    const train::CheckpointInfo info = train::read_checkpoint_info(*out);
    std::cout << *out << ": upgraded, checksum verified; " << info.parameters << " parameters, epoch " << info.epoch << "\n";
  });
}

RegisterCommand reg("export-weights", add_export);
RegisterCommand reg_upgrade("upgrade-checkpoint", add_upgrade);
RegisterCommand reg_model("export-model", add_export_model);

}  // namespace
}  // namespace r2s2::tools
