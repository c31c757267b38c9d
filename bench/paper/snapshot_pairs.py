"""How many close-pair examples a per-cell equivariant completion needs (docs/training.md, "Curriculum").

A PyTorch-Python exploration beside the C++ trainer: the local model's per-cell core (Gram-matrix invariants
and log-SNR -> MLP -> complex weights W, y = W x, no output bias) trained on single 16-element lambda/2 ULA
snapshots, the central 4 given, with L1 in element and beam space. PAIR of the snapshots hold one close pair
(2-40 deg apart, the second 0-6 dB weaker), the rest 1-3 free waves within +-50 deg (the others WEAK dB down
at most). SNR 0-40 dB. It then measures the two-target resolution as `r2s2 resolution` does (ideal
condition, 30 dB, 100 trials, centre within +-10 deg, 90 % resolved, two peaks within a quarter of the
separation and a 3 dB dip), on a 1 deg grid.

Usage: python3 bench/paper/snapshot_pairs.py SEED WIDTH LAYERS STEPS PAIR WEAK LOSS   (LOSS: abs or rel)
  e.g. python3 bench/paper/snapshot_pairs.py 1 64 2 3000 0.5 20 abs
Prints the resolution of the input FFT (4 elements), the full FFT (16) and the completed array, in deg.
"""
import math, sys, time, numpy as np, torch
torch.set_num_threads(2)
N, CIN = 16, 4
KNOWN = list(range(6, 10)); MISS = [c for c in range(N) if c not in KNOWN]
rng = np.random.default_rng(int(sys.argv[1]) if len(sys.argv) > 1 else 1)
H = int(sys.argv[2]) if len(sys.argv) > 2 else 64
L = int(sys.argv[3]) if len(sys.argv) > 3 else 2
STEPS = int(sys.argv[4]) if len(sys.argv) > 4 else 3000
PAIR = float(sys.argv[5]) if len(sys.argv) > 5 else 0.5   # fraction of close equal-ish pairs
WEAK = float(sys.argv[6]) if len(sys.argv) > 6 else 20.0
LOSSW = sys.argv[7] if len(sys.argv) > 7 else "abs"
c_idx = np.arange(N)

def draw(B):
    K = rng.integers(1, 4, B)
    x = np.zeros((B, N), np.complex128)
    snr = rng.uniform(0, 40, B)
    pair = rng.random(B) < PAIR
    for b in range(B):
        if pair[b]:
            cen = rng.uniform(-40, 40); sep = rng.uniform(2, 40)
            th = np.deg2rad([cen - sep / 2, cen + sep / 2]); amp = np.array([1.0, 10 ** (-rng.uniform(0, 6) / 20)])
        else:
            th = np.deg2rad(rng.uniform(-50, 50, K[b])); amp = 10 ** (-np.r_[0, rng.uniform(0, WEAK, K[b] - 1)] / 20)
        ph = np.exp(1j * rng.uniform(0, 2 * np.pi, len(th)))
        x[b] = (amp * ph * np.exp(1j * np.pi * np.outer(c_idx, np.sin(th)))).sum(1)
    sig = 10 ** (-snr / 20)
    noise = (rng.standard_normal((B, N)) + 1j * rng.standard_normal((B, N))) / math.sqrt(2) * sig[:, None]
    return torch.tensor(x + noise, dtype=torch.complex64), torch.tensor(sig, dtype=torch.float32)

iu = torch.triu_indices(CIN, CIN, 1)
def features(xin, noise):
    g = xin[:, :, None] * xin[:, None, :].conj()
    n2 = (xin.abs() ** 2).sum(1).clamp_min(1e-30)
    g = g / n2[:, None, None]
    diag = torch.diagonal(g, dim1=1, dim2=2).real
    off = g[:, iu[0], iu[1]]
    lsnr = torch.log10(n2 / CIN / noise ** 2).clamp_min(-6)[:, None]
    return torch.cat([diag, off.real, off.imag, lsnr / 2], 1)

class Net(torch.nn.Module):
    def __init__(s):
        super().__init__()
        layers = [torch.nn.Linear(CIN * CIN + 1, H), torch.nn.LeakyReLU(0.2)]
        for _ in range(L): layers += [torch.nn.Linear(H, H), torch.nn.LeakyReLU(0.2)]
        s.body = torch.nn.Sequential(*layers)
        s.out = torch.nn.Linear(H, 2 * len(MISS) * CIN, bias=False)
        torch.nn.init.zeros_(s.out.weight)
    def forward(s, x, noise):
        xin = x[:, KNOWN]
        w = s.out(s.body(features(xin, noise))).view(-1, len(MISS), CIN, 2)
        w = torch.complex(w[..., 0], w[..., 1])
        y = torch.zeros(x.shape[0], N, dtype=torch.complex64)
        y[:, KNOWN] = xin
        y[:, MISS] = (w @ xin[:, :, None])[..., 0]
        return y

def resolved(y, t1, t2, nfft=1024):
    s = np.abs(np.fft.fftshift(np.fft.fft(y, nfft))) ** 2  # steering exp(+j pi c sin): bin k -> sin = 2k/nfft
    sine = (np.arange(nfft) - nfft // 2) * 2.0 / nfft
    pk = [j for j in range(1, nfft - 1) if abs(sine[j]) <= 1 and s[j] > s[j - 1] and s[j] >= s[j + 1]]
    if len(pk) < 2: return False
    pk = sorted(pk, key=lambda j: -s[j])[:2]; a, b = min(pk), max(pk)
    ea, eb = math.asin(sine[a]), math.asin(sine[b]); lo, hi = min(t1, t2), max(t1, t2); q = 0.25 * (hi - lo)
    if abs(ea - lo) > q or abs(eb - hi) > q: return False
    dip = s[a:b + 1].min(); weak = min(s[a], s[b])
    return dip <= 0 or 10 * math.log10(weak / dip) >= 3

def res_rate(fn, sep, trials=100, snr=30, seed=7):
    r = np.random.default_rng(seed); ok = 0
    for t in range(trials):
        cen = r.uniform(-10, 10); th = np.deg2rad([cen - sep / 2, cen + sep / 2])
        ph = np.exp(1j * r.uniform(0, 2 * np.pi, 2))
        sig = 10 ** (-snr / 20)
        x = (ph * np.exp(1j * np.pi * np.outer(c_idx, np.sin(th)))).sum(1) + sig * (r.standard_normal(N) + 1j * r.standard_normal(N)) / math.sqrt(2)
        y = fn(x, sig)
        ok += resolved(y, th[0], th[1])
    return ok / trials

def threshold(fn):
    for sep in np.arange(60, 0, -1.0):
        if res_rate(fn, sep) < 0.9: return sep + 1
    return 1

net = Net(); opt = torch.optim.Adam(net.parameters(), 3e-3)
sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, STEPS, 3e-6)
t0 = time.time()
for step in range(STEPS):
    x, sig = draw(256)
    y = net(x, sig)
    e = (y - x)
    bf = torch.fft.fft(e, 64, dim=1)
    if LOSSW == "rel":
        nrm = x.abs().mean(1, keepdim=True)
        loss = (e.abs() / nrm).mean() + (bf.abs() / nrm).mean() / 8
    else:
        loss = e.abs().mean() + bf.abs().mean() / 8
    opt.zero_grad(); loss.backward(); opt.step(); sched.step()
    if step % 1000 == 0: print(step, float(loss), f"{time.time()-t0:.0f}s", flush=True)
def model_fn(x, sig):
    with torch.no_grad():
        xt = torch.tensor(x[None], dtype=torch.complex64); xt[:, MISS] = 0
        return net(xt, torch.tensor([sig], dtype=torch.float32))[0].numpy()
def input_fn(x, sig):
    y = np.zeros_like(x); y[KNOWN] = x[KNOWN]; return y
print("args", sys.argv[1:], "train s", round(time.time() - t0))
print("input", threshold(input_fn), "full", threshold(lambda x, s: x), "model", threshold(model_fn), flush=True)
