"""The R2-S2 network of train/src/model.h in PyTorch, with the same parameter names, so the weights that
`r2s2 train` exports (RUN/weights.pt, a dict of named tensors) load with

    import torch, sys
    sys.path.insert(0, "bench/train")
    from r2s2_model import R2S2Net
    sd = torch.load("RUN/weights.pt")                     # {name: tensor}
    net = R2S2Net(ula_channels=16, input_positions=[6, 7, 8, 9])  # widths as in RUN/config.json "model"
    net.load_state_dict(sd)
    y = net(x)   # x: (batch, inputs, 2, range, Doppler) -> (batch, 16, 2, range, Doppler)

It is also the Python side of bench/train (same model, same training step).
"""
import math

import torch
import torch.nn as nn
import torch.nn.functional as F


class ConvBlock(nn.Module):
    def __init__(self, cin, cout, slope):
        super().__init__()
        self.slope = slope
        self.conv1 = nn.Conv2d(cin, cout, 3, padding=1, bias=False)
        self.norm1 = nn.InstanceNorm2d(cout, affine=True)
        self.conv2 = nn.Conv2d(cout, cout, 3, padding=1, bias=False)
        self.norm2 = nn.InstanceNorm2d(cout, affine=True)

    def forward(self, x):
        x = F.leaky_relu(self.norm1(self.conv1(x)), self.slope)
        return F.leaky_relu(self.norm2(self.conv2(x)), self.slope)


class ChannelAttention(nn.Module):
    """Self-attention across antenna-channel tokens, each an (E, R, D) map; logits are per-cell scaled dot
    products averaged over the cells."""

    def __init__(self, embed_dim, heads):
        super().__init__()
        self.heads = heads
        self.qkv = nn.Conv2d(embed_dim, 3 * embed_dim, 1)
        self.proj = nn.Conv2d(embed_dim, embed_dim, 1)

    def forward(self, x):  # (B, L, E, R, D)
        b, l, e, r, d = x.shape
        dh = e // self.heads
        t = self.qkv(x.reshape(b * l, e, r, d)).view(b, l, 3, self.heads, dh * r * d).permute(2, 0, 3, 1, 4)
        q, k, v = t[0], t[1], t[2]
        w = torch.softmax(torch.matmul(q, k.transpose(-1, -2)) / (r * d * math.sqrt(dh)), -1)
        o = torch.matmul(w, v).view(b, self.heads, l, dh, r, d).permute(0, 2, 1, 3, 4, 5).reshape(b * l, e, r, d)
        return x + self.proj(o).view(b, l, e, r, d)


class R2S2Net(nn.Module):
    def __init__(self, ula_channels, input_positions, width=16, depth=4, embed_dim=8, heads=2, leaky_slope=0.2,
                 max_width=128):
        super().__init__()
        self.n, self.depth, self.e = ula_channels, depth, embed_dim
        self.register_buffer("input_index", torch.tensor(list(input_positions)), persistent=False)
        cin = len(input_positions)
        widths = [min(width << lvl, max_width) if max_width > 0 else width << lvl for lvl in range(depth + 1)]
        self.embed = nn.Conv2d(2, embed_dim, 3, padding=1)
        self.pos_in = nn.Parameter(torch.randn(ula_channels, embed_dim) * 0.1)
        self.attn_in = ChannelAttention(embed_dim, heads)
        self.enc = nn.ModuleList(
            [ConvBlock(cin * embed_dim if lvl == 0 else widths[lvl - 1], widths[lvl], leaky_slope) for lvl in range(depth + 1)])
        self.up = nn.ModuleList([
            nn.ConvTranspose2d(widths[lvl + 1], widths[lvl], 3, stride=2, padding=1, output_padding=1, bias=False)
            for lvl in range(depth)])
        self.dec = nn.ModuleList([ConvBlock(2 * widths[lvl], widths[lvl], leaky_slope) for lvl in range(depth)])
        self.head = nn.Conv2d(widths[0], ula_channels * embed_dim, 1)
        self.pos_out = nn.Parameter(torch.randn(ula_channels, embed_dim) * 0.1)
        self.attn_out = ChannelAttention(embed_dim, heads)
        self.outc = nn.Conv2d(embed_dim, 2, 1)

    def forward(self, x):  # (B, Cin, 2, R, D)
        b, cin, _, r, d = x.shape
        m = 1 << self.depth
        rp, dp = (r + m - 1) // m * m, (d + m - 1) // m * m
        if (rp, dp) != (r, d):
            x = F.pad(x, (0, dp - d, 0, rp - r))
        y = self.embed(x.reshape(b * cin, 2, rp, dp)).view(b, cin, self.e, rp, dp)
        y = y + self.pos_in.index_select(0, self.input_index).view(1, cin, self.e, 1, 1)
        y = self.attn_in(y).reshape(b, cin * self.e, rp, dp)
        skips = []
        for lvl in range(self.depth):
            y = self.enc[lvl](y)
            skips.append(y)
            y = F.avg_pool2d(y, 2)
        y = self.enc[self.depth](y)
        for lvl in reversed(range(self.depth)):
            y = self.dec[lvl](torch.cat([self.up[lvl](y), skips[lvl]], 1))
        y = self.head(y).view(b, self.n, self.e, rp, dp) + self.pos_out.view(1, self.n, self.e, 1, 1)
        y = self.attn_out(y)
        out = self.outc(y.reshape(b * self.n, self.e, rp, dp)).view(b, self.n, 2, rp, dp)
        return out[..., :r, :d]


# ---- the loss of train/src/loss.h (paper eq. 4-13), for the benchmark's training step ----------------------

def _smooth_l1(u, beta):
    a = u.abs()
    return torch.where(a < beta, 0.5 * a * a / beta, a - 0.5 * beta)


def r2s2_loss(pred, label, known, in_array, weights=(1, 1, 0.1, 1, 1, 0.1), beta=0.5, nfft=0, denominator=None):
    """pred, label: (B, N, 2, R, D); known: (B, N); in_array: (N). Same definitions as train/src/loss.h."""
    b, n = pred.shape[0], pred.shape[1]
    p = torch.complex(pred[:, :, 0], pred[:, :, 1])
    l = torch.complex(label[:, :, 0], label[:, :, 1])
    lw = (1 - known) * in_array.view(1, -1)

    def over_channels(v):
        return (v * lw).sum(1) / lw.sum(1).clamp_min(1.0)

    total = torch.zeros(b)
    w = weights
    if w[0] > 0:
        total = total + w[0] * over_channels((p - l).abs().square().mean((2, 3)))
    if w[1] > 0:
        total = total + w[1] * over_channels(_smooth_l1(p.abs() - l.abs(), beta).mean((2, 3)))
    if w[2] > 0:
        m = p.abs()
        tv = (m[:, :, 1:] - m[:, :, :-1]).abs().mean((2, 3)) + (m[:, :, :, 1:] - m[:, :, :, :-1]).abs().mean((2, 3))
        total = total + w[2] * over_channels(tv)
    if w[3] > 0 or w[4] > 0 or w[5] > 0:
        k = known.view(b, n, 1, 1)
        a = in_array.view(1, n, 1, 1)
        asm = (k * l + (1 - k) * p) * a
        size = nfft if nfft > 0 else n
        scale = 1.0 / math.sqrt(max(1.0, float(in_array.sum())))
        pbf = torch.fft.fftshift(torch.fft.fft(asm, size, 1) * scale, dim=1)
        lbf = torch.fft.fftshift(torch.fft.fft(l * a, size, 1) * scale, dim=1)
        if w[3] > 0:
            total = total + w[3] * (pbf - lbf).abs().square().mean((1, 2, 3))
        if w[4] > 0:
            total = total + w[4] * _smooth_l1(pbf.abs() - lbf.abs(), beta).mean((1, 2, 3))
        if w[5] > 0:
            m = pbf.abs()
            tv = (m[:, 1:] - m[:, :-1]).abs().mean((1, 2, 3)) + (m[:, :, 1:] - m[:, :, :-1]).abs().mean((1, 2, 3))
            total = total + w[5] * tv
    return total.sum() / (denominator if denominator else b)
