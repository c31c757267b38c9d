"""r2s2 data for PyTorch: a torch.utils.data.Dataset that yields exactly the normalised input, label and mask
tensors the C++ trainer uses (docs/training.md, "Data and normalisation"), so a network can be trained in
Python on r2s2 datasets. Needs PyTorch (Debian: python3-torch).
"""
import json

import torch
import torch.utils.data

from . import _r2s2


class TrainingDataset(torch.utils.data.Dataset):
    """Samples of one split of an r2s2 dataset, one per frame.

    Each item is a dict of
      label:  (channels, 2, range, Doppler) float32, the full ULA cube divided by the frame's divisor
              (real and imaginary planes),
      input:  the label with the channels that are not model inputs zeroed,
      known:  (channels,) float32, 1 where the channel is a model input,
      scale:  the divisor (multiply a prediction by it for physical units), and frame: the frame index.

    config: a training config (dict or JSON text, as r2s2 train --config takes); its task, data and seed set the
    partition, the processing and the missing-channel masks. epoch: < 0 for the evaluation masks, else the
    masks of that training epoch (missing task).
    """

    def __init__(self, path, config=None, split="train", epoch=-1):
        text = json.dumps(config) if isinstance(config, dict) else (config or "{}")
        self._samples = _r2s2.TrainingSamples(path, text, split)
        self.epoch = epoch

    def __len__(self):
        return len(self._samples)

    def __getitem__(self, i):
        x, known, scale, frame = self._samples.item(int(i), self.epoch)
        label = torch.from_numpy(x)
        known_t = torch.from_numpy(known)
        return {"input": label * known_t[:, None, None, None], "label": label, "known": known_t,
                "scale": float(scale), "frame": int(frame)}
