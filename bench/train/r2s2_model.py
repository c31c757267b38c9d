"""The R2-S2 networks of train/src/model.h in PyTorch, with the same parameter names, so the weights that
`r2s2 train` exports (RUN/weights.pt, a dict of named tensors) load with

    import json, torch, sys
    sys.path.insert(0, "bench/train")
    from r2s2_model import build_model
    sd = torch.load("RUN/weights.pt")                     # {name: tensor}
    cfg = json.load(open("RUN/config.json"))["model"]     # arch, equivariant, widths...
    net = build_model(ula_channels=16, input_positions=[6, 7, 8, 9], **cfg)
    net.load_state_dict(sd)
    y = net(x)   # x: (batch, inputs, 2, range, Doppler) -> (batch, 16, 2, range, Doppler)

It is also the Python side of bench/train (same model, same training step).
"""
import math

import torch
import torch.nn as nn
import torch.nn.functional as F

# The constants of train/src/model.cpp (see the comments there).
CELL_POWER_FLOOR = 1e-30
LOG_SNR_FLOOR = 1e-6


def cpu_has_avx512_bf16():
    """model.bf16 autocasts only where the CPU has AVX512-BF16, as train/src/torch_util.cpp decides."""
    try:
        with open("/proc/cpuinfo") as f:
            return any(line.startswith("flags") and "avx512_bf16" in line.split() for line in f)
    except OSError:
        return False


def gram_pairs(x, pi, pj):
    """x_i conj(x_j) / |x|^2 per cell for the index pairs (pi, pj): real and imaginary parts (B, P, R, D)."""
    xr, xi = x[:, :, 0], x[:, :, 1]
    inv = 1.0 / (xr.square() + xi.square()).sum(1, keepdim=True).clamp_min(CELL_POWER_FLOOR)
    ar, ai = xr.index_select(1, pi), xi.index_select(1, pi)
    br, bi = xr.index_select(1, pj), xi.index_select(1, pj)
    return (ar * br + ai * bi) * inv, (ai * br - ar * bi) * inv


def log_snr(x):
    """log10 of the cell power over the frame's median cell power, floored: (B, 1, R, D)."""
    power = x.square().sum((1, 2)).unsqueeze(1)
    median = power.flatten(1).median(1).values.clamp_min(CELL_POWER_FLOOR).view(-1, 1, 1, 1)
    return (power / median).clamp_min(LOG_SNR_FLOOR).log10()


def apply_cell_weights(w, x):
    """y = W x per cell: w (B, N, Cin, 2, R, D), x (B, Cin, 2, R, D) -> (B, N, 2, R, D)."""
    wr, wi = w[:, :, :, 0], w[:, :, :, 1]
    xr, xi = x[:, :, 0].unsqueeze(1), x[:, :, 1].unsqueeze(1)
    return torch.stack([(wr * xr - wi * xi).sum(2), (wr * xi + wi * xr).sum(2)], 2)


def _pairs(cin):
    """Gram index pairs: all (i, j) row-major; the upper triangle i <= j; the positions of i < j in it."""
    pi = [i for i in range(cin) for _ in range(cin)]
    pj = [j for _ in range(cin) for j in range(cin)]
    tri = [(i, j) for i in range(cin) for j in range(i, cin)]
    tri_im = [k for k, (i, j) in enumerate(tri) if j > i]
    return [torch.tensor(v, dtype=torch.long) for v in (pi, pj, [i for i, _ in tri], [j for _, j in tri], tri_im)]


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
        t = self.qkv(x.reshape(b * l, e, r, d)).reshape(b, l, 3, self.heads, dh * r * d).permute(2, 0, 3, 1, 4)
        q, k, v = t[0], t[1], t[2]
        w = torch.softmax(torch.matmul(q, k.transpose(-1, -2)) / (r * d * math.sqrt(dh)), -1)
        o = torch.matmul(w, v).reshape(b, self.heads, l, dh, r, d).permute(0, 2, 1, 3, 4, 5).reshape(b * l, e, r, d)
        return x + self.proj(o).reshape(b, l, e, r, d)


class R2S2Net(nn.Module):
    """model.arch "unet" (optionally equivariant: y = W x with W from the cell invariants)."""

    def __init__(self, ula_channels, input_positions, width=16, depth=4, embed_dim=8, heads=2, leaky_slope=0.2,
                 max_width=128, equivariant=False, channels_last=False, bf16=False):
        super().__init__()
        self.n, self.depth, self.e = ula_channels, depth, embed_dim
        self.equivariant, self.channels_last = equivariant, channels_last
        self.bf16 = bf16 and cpu_has_avx512_bf16()
        self.register_buffer("input_index", torch.tensor(list(input_positions)), persistent=False)
        cin = len(input_positions)
        self.pi, self.pj, _, _, _ = _pairs(cin)
        widths = [min(width << lvl, max_width) if max_width > 0 else width << lvl for lvl in range(depth + 1)]
        self.embed = nn.Conv2d(2 * cin + 1 if equivariant else 2, embed_dim, 3, padding=1)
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
        self.outc = nn.Conv2d(embed_dim, 2 * cin if equivariant else 2, 1, bias=not equivariant)

    def forward(self, x):  # (B, Cin, 2, R, D)
        b, cin, _, r, d = x.shape
        m = 1 << self.depth
        rp, dp = (r + m - 1) // m * m, (d + m - 1) // m * m
        tokens = x
        if self.equivariant:
            gre, gim = gram_pairs(x, self.pi, self.pj)
            tokens = torch.cat([gre.view(b, cin, cin, r, d), gim.view(b, cin, cin, r, d),
                                log_snr(x).unsqueeze(1).expand(b, cin, 1, r, d)], 2)
        planes = tokens.shape[2]
        if (rp, dp) != (r, d):
            tokens = F.pad(tokens, (0, dp - d, 0, rp - r))
        t = tokens.reshape(b * cin, planes, rp, dp)
        if self.channels_last:
            t = t.contiguous(memory_format=torch.channels_last)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bf16):
            y = self.embed(t).reshape(b, cin, self.e, rp, dp)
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
            y = self.head(y).reshape(b, self.n, self.e, rp, dp) + self.pos_out.view(1, self.n, self.e, 1, 1)
            y = self.attn_out(y)
            out = self.outc(y.reshape(b * self.n, self.e, rp, dp))
        out = out.float().reshape(b, self.n, -1, rp, dp)[..., :r, :d]
        if not self.equivariant:
            return out
        return apply_cell_weights(out.reshape(b, self.n, cin, 2, r, d), x)


class LocalNet(nn.Module):
    """model.arch "local": per cell (and a k x k neighbourhood), parameters shared by all cells."""

    def __init__(self, ula_channels, input_positions, equivariant=False, local_kernel=3, local_width=32,
                 local_layers=2, leaky_slope=0.2, channels_last=False, bf16=False):
        super().__init__()
        self.n, self.equivariant, self.slope, self.channels_last = ula_channels, equivariant, leaky_slope, channels_last
        self.bf16 = bf16 and cpu_has_avx512_bf16()
        cin = len(input_positions)
        _, _, self.ti, self.tj, self.tri_im = _pairs(cin)
        h = local_width
        self.local_in = nn.Conv2d(cin * cin + 1 if equivariant else 2 * cin, h, 1)
        self.local_ctx = (nn.Conv2d(h, h, local_kernel, padding=local_kernel // 2, groups=h)
                          if local_kernel > 1 else None)
        self.local_hidden = nn.ModuleList([nn.Conv2d(h, h, 1) for _ in range(local_layers)])
        self.local_out = nn.Conv2d(h, ula_channels * (2 * cin if equivariant else 2), 1, bias=not equivariant)

    def forward(self, x):  # (B, Cin, 2, R, D)
        b, cin, _, r, d = x.shape
        if self.equivariant:
            gre, gim = gram_pairs(x, self.ti, self.tj)
            f = torch.cat([gre, gim.index_select(1, self.tri_im), log_snr(x)], 1)
        else:
            f = x.reshape(b, 2 * cin, r, d)
        if self.channels_last:
            f = f.contiguous(memory_format=torch.channels_last)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bf16):
            y = F.leaky_relu(self.local_in(f), self.slope)
            if self.local_ctx is not None:
                y = F.leaky_relu(self.local_ctx(y), self.slope)
            for layer in self.local_hidden:
                y = F.leaky_relu(layer(y), self.slope)
            out = self.local_out(y)
        out = out.float()
        if not self.equivariant:
            return out.reshape(b, self.n, 2, r, d)
        return apply_cell_weights(out.reshape(b, self.n, cin, 2, r, d), x)


_UNET_KEYS = ("width", "depth", "embed_dim", "heads", "leaky_slope", "max_width", "equivariant", "channels_last",
              "bf16")
_LOCAL_KEYS = ("equivariant", "local_kernel", "local_width", "local_layers", "leaky_slope", "channels_last", "bf16")


def build_model(ula_channels, input_positions, arch="unet", **model_cfg):
    """The network a config's "model" section describes (every key of it accepted)."""
    known = set(_UNET_KEYS) | set(_LOCAL_KEYS)
    unknown = set(model_cfg) - known
    if unknown:
        raise ValueError(f"unknown model keys {sorted(unknown)}")
    if arch == "unet":
        return R2S2Net(ula_channels, input_positions, **{k: v for k, v in model_cfg.items() if k in _UNET_KEYS})
    if arch == "local":
        return LocalNet(ula_channels, input_positions, **{k: v for k, v in model_cfg.items() if k in _LOCAL_KEYS})
    raise ValueError(f"model arch {arch!r}: must be unet or local")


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
