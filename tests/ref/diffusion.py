"""Reference schedule, DCT, padding and DDIM masked completion (specification §2, §4).

A test oracle for core/dct.c and core/diffusion.c, written from the specification:

    s = cosine_schedule(1000)                          # float64 beta, alpha_bar (0-indexed)
    D = dct_matrix(W, K)                               # float32 (K, W), orthonormal DCT-II
    tau, tau_prev = ddim_timesteps(1000, 10)           # [1, 101, ..., 901], [0, 1, ..., 801]
    out = complete(net, s, D, known, mask, noise, steps=10, pad="both")

Precision policy (what core/ does too): the schedule and the DCT matrix are computed in
float64; the DCT matrix is rounded to float32 once; network and signal arithmetic is float32.
The inverse transform is D^T (the C side's mdc_dct_inverse), which equals HumanMAC's
inv(D)[:, :K] up to float64 rounding.
"""

import math

import numpy as np
import torch


# ------------------------------------------------------------------ schedule

def cosine_schedule(T=1000, s=0.008):
    """§2: f(t) = cos^2(((t/T) + s)/(1 + s) pi/2), t = 0..T; beta_i = clip(1 - f(i+1)/f(i),
    0, 0.999); alpha_bar = cumprod(1 - beta) recomputed from the clipped betas."""
    t = np.arange(T + 1, dtype=np.float64)
    f = np.cos(((t / T) + s) / (1 + s) * math.pi / 2) ** 2
    ab = f / f[0]
    beta = np.clip(1 - ab[1:] / ab[:-1], 0, 0.999)
    return {"beta": beta, "alpha_bar": np.cumprod(1 - beta)}


def ddim_timesteps(T, steps):
    """HumanMAC: tau = range(0, T, T // steps) + 1, tau_prev = [0] + tau[:-1], generalised as
    core/schedule.c does: tau_i = 1 + floor(i T / steps); with steps == T, tau_i = i and
    tau_prev_0 = -1 (the clean level, alpha_bar = 1)."""
    if steps == T:
        return list(range(T)), [-1] + list(range(T - 1))
    tau = [1 + (i * T) // steps for i in range(steps)]
    return tau, [0] + tau[:-1]


# ------------------------------------------------------------------ DCT

def dct_matrix(W, K):
    """§1.1: D[k, i] = w_k cos(pi (i + 1/2) k / W), w_0 = sqrt(1/W), w_k = sqrt(2/W); rows
    0..K-1, built in float64 and rounded to float32."""
    k = np.arange(K, dtype=np.float64)[:, None]
    i = np.arange(W, dtype=np.float64)[None, :]
    w = np.where(k == 0, math.sqrt(1.0 / W), math.sqrt(2.0 / W))
    return torch.from_numpy((w * np.cos(math.pi * (i + 0.5) * k / W)).astype(np.float32))


# ------------------------------------------------------------------ padding

def pad_both_ends(known, mask):
    """MDC-Net LastFrame (§1.10), per feature column: an unknown entry takes the value of the
    nearest known frame of its column, before or after; a tie goes to the earlier frame; a
    column with no known frame is 0. known, mask: (W, F) float32 tensors."""
    W, F = known.shape
    out = torch.zeros_like(known)
    m = mask.numpy() != 0
    for c in range(F):
        idx = np.nonzero(m[:, c])[0]
        if idx.size == 0:
            continue
        for i in range(W):
            d = np.abs(idx - i)
            j = idx[np.argmin(d)]          # argmin returns the first minimum: earlier frame
            out[i, c] = known[j, c]
    return out


def pad_last_frame(known, mask):
    """HumanMAC LastFrame, per column: hold the previous known frame; before the first known
    frame use the first known frame; a column with no known frame is 0."""
    W, F = known.shape
    out = torch.zeros_like(known)
    m = mask.numpy() != 0
    for c in range(F):
        idx = np.nonzero(m[:, c])[0]
        if idx.size == 0:
            continue
        for i in range(W):
            prev = idx[idx <= i]
            j = prev[-1] if prev.size else idx[0]
            out[i, c] = known[j, c]
    return out


PADS = {"both": pad_both_ends, "last": pad_last_frame}


# ------------------------------------------------------------------ sampling

def ddim_update(x, eps, ab_t, ab_tp, eta=0.0, z=None):
    """§4.1 steps 2-3 (Song et al. 2021 eq. 12): x0 = (x - sqrt(1 - ab_t) eps) / sqrt(ab_t),
    no clipping; sigma = eta sqrt((1 - ab_tp)/(1 - ab_t)) sqrt(1 - ab_t/ab_tp);
    x <- sqrt(ab_tp) x0 + sqrt(1 - ab_tp - sigma^2) eps + sigma z. HumanMAC runs eta = 0."""
    x0 = (x - math.sqrt(1 - ab_t) * eps) / math.sqrt(ab_t)
    sigma = eta * math.sqrt((1 - ab_tp) / (1 - ab_t)) * math.sqrt(1 - ab_t / ab_tp)
    out = math.sqrt(ab_tp) * x0 + math.sqrt(max(1 - ab_tp - sigma * sigma, 0.0)) * eps
    return out + sigma * z if sigma > 0 else out


def complete(net, sched, D, known, mask, noise, steps, pad="both", use_cond=True, eta=0.0,
             trace=None):
    """One DDIM masked completion (§4.1) with replayed noise.

    known, mask: (W, F) float32; D: (K, W) float32; noise: (n_draws, K*F) float32, consumed
    in order (the draw order of core/diffusion.c): row 0 is the initial x, then per step
    (a) z when eta > 0, (b) the completion's fresh eps'; neither at tp = -1, where the known
    part is used clean. Returns (x (K, F), frames (W, F), cond (K, F)). trace (dict of lists) receives the
    per-step t, tp, eps and x for bisecting."""
    K, W = D.shape
    F = known.shape[1]
    ab = sched["alpha_bar"]
    T = len(ab)
    tau, tau_prev = ddim_timesteps(T, steps)
    padded = PADS[pad](known, mask)
    known_dct = D @ padded                                       # (K, F)
    cond = known_dct if use_cond else None
    draw = iter(noise)
    x = next(draw).reshape(K, F).clone()
    for i in reversed(range(steps)):
        t, tp = tau[i], tau_prev[i]
        with torch.no_grad():
            eps = net(x[None], torch.tensor([t]), None if cond is None else cond[None],
                      torch.ones(1))[0]
        ab_p = ab[tp] if tp >= 0 else 1.0
        z = next(draw).reshape(K, F) if eta > 0 and tp >= 0 else None
        x = ddim_update(x, eps, ab[t], ab_p, eta, z)
        if tp >= 0:
            k = math.sqrt(ab_p) * known_dct + math.sqrt(1 - ab_p) * next(draw).reshape(K, F)
        else:
            k = known_dct
        mixed = mask * (D.T @ k) + (1 - mask) * (D.T @ x)       # (W, F), time domain
        x = D @ mixed
        if trace is not None:
            trace.setdefault("t", []).append(t)
            trace.setdefault("tp", []).append(tp)
            trace.setdefault("eps", []).append(eps.reshape(-1))
            trace.setdefault("x", []).append(x.reshape(-1))
    return x, D.T @ x, known_dct, padded


def _self_check():
    s = cosine_schedule(1000)
    # §2 reference table (double precision).
    want = {0: (4.128e-5, 0.999959), 11: (9.473e-5, 0.999184), 500: (3.156e-3, 0.49229),
            991: (0.20987, 1.554e-4), 999: (0.999, 2.429e-9)}
    for t, (b, a) in want.items():
        assert abs(s["beta"][t] - b) <= 1e-3 * b and abs(s["alpha_bar"][t] - a) <= 1e-3 * a, t
    print("cosine schedule matches the §2 table: ok")
    assert ddim_timesteps(1000, 100)[0][-1] == 991 and ddim_timesteps(1000, 100)[1][:2] == [0, 1]
    assert ddim_timesteps(1000, 3) == ([1, 334, 667], [0, 1, 334])
    D = dct_matrix(125, 125).double()
    err = (D @ D.T - torch.eye(125, dtype=torch.float64)).abs().max().item()
    print(f"DCT orthonormality |D D^T - I| = {err:.2e}")
    assert err < 1e-6
    known = torch.arange(7.0)[:, None].repeat(1, 2)
    mask = torch.zeros(7, 2)
    mask[[0, 1, 5], 0] = 1
    mask[3, 1] = 1
    p = pad_both_ends(known, mask)
    assert p[:, 0].tolist() == [0, 1, 1, 1, 5, 5, 5] and p[:, 1].tolist() == [3] * 7, p
    print("both-ends padding (tie -> earlier): ok")


if __name__ == "__main__":
    _self_check()
