"""r2s2.torch: the trainer's samples in PyTorch, equal to the normalisation rule computed here from the core
chain, and good enough to take a few optimiser steps of a tiny network."""
import numpy as np
import pytest

import r2s2

torch = pytest.importorskip("torch")
import r2s2.torch as r2t  # noqa: E402


def test_samples_follow_the_input_rms_rule(dataset, radar):
    ds = r2t.TrainingDataset(dataset, {"task": {"name": "superres", "input_count": 4}}, split="train")
    assert len(ds) == 2
    s = ds[1]
    assert s["label"].shape == (16, 2, radar.range_bins, radar.doppler_bins)
    known = s["known"].numpy().astype(bool)
    assert list(np.nonzero(known)[0]) == [6, 7, 8, 9]  # the central 4 of 16
    # The same frame through the bindings' core chain, normalised by the RMS of the input channels.
    ula = r2r_ula = r2s2.extract_ula(r2s2.range_doppler(r2s2.Dataset(dataset)[1]["adc"], radar, threads=1), radar)
    divisor = np.sqrt(np.mean(np.abs(ula[known]) ** 2))
    assert s["scale"] == pytest.approx(divisor, rel=1e-5)
    label = s["label"].numpy()
    # float32 sums in two orders: equal to a few ulps of the largest value.
    np.testing.assert_allclose(label[:, 0] + 1j * label[:, 1], r2r_ula / divisor, rtol=0, atol=1e-5 * np.abs(ula).max() / divisor)
    assert torch.all(s["input"][~torch.from_numpy(known)] == 0)


def test_a_tiny_network_trains_on_it(dataset):
    ds = r2t.TrainingDataset(dataset, {"task": {"name": "superres"}})
    loader = torch.utils.data.DataLoader(ds, batch_size=2, shuffle=False)
    torch.manual_seed(0)
    net = torch.nn.Conv2d(32, 32, 1)  # channels x (re, im) in, the same out
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    losses = []
    for _ in range(15):
        for batch in loader:
            b = batch["input"].shape[0]
            x = batch["input"].reshape(b, 32, *batch["input"].shape[3:])
            y = batch["label"].reshape(b, 32, *batch["label"].shape[3:])
            loss = torch.mean(torch.abs(net(x) - y))
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
    assert losses[-1] < 0.5 * losses[0]


def test_bad_config_names_the_key(dataset):
    with pytest.raises(r2s2.Error, match="task.widht|widht"):
        r2t.TrainingDataset(dataset, {"task": {"widht": 3}})
