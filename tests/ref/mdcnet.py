"""PyTorch reference of the MDC-Net / HumanMAC denoiser, written from the specification.

Source: the specification's §1 (network) and §1.10 (MDC-Net's gate and MDM time embedder);
see docs/ARCHITECTURE.md, "References in comments". This is a test oracle for core/model.c, not a training codebase: it is
kept short and literal, and every parameter carries exactly the authors' state_dict name,
which core/model.c uses too, so a state_dict written here loads in C unchanged.

    cfg = config("tiny")                       # or "paper", "humanmac", or a dict
    net = MDCNet(cfg).eval()
    eps = net(x, t, cond, has_cond)            # x, cond (B, K, F); t (B,) int; has_cond (B,)

Shapes: B batch, K = n_coef DCT tokens, F = n_feat features, D = latent, H = heads.

Run `/usr/bin/python3 tests/ref/mdcnet.py` for the self-check: parameter counts of the paper
config (16,838,704) and HumanMAC (28,401,712), and the zero-init identity (output exactly 0).
"""

import math

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as Fn

# Mirrors mdc_model_config_t (core/model.h) field for field. temb: "humanmac" or "mdm".
PAPER = dict(n_blocks=4, latent=512, ffn=1024, heads=8, n_coef=20, n_feat=48, gate=1, skips=1,
             cond=1, temb="mdm", dropout=0.2, layout=0, window=125, t_his=20, t_fut=15,
             rate_hz=50, schedule=0, n_steps=1000)
HUMANMAC = dict(PAPER, n_blocks=8, gate=0, temb="humanmac", t_his=25, t_fut=0)
# Golden-fixture configs: small enough to commit, big enough to exercise every branch.
# TINY is core/model.c's "tiny" (mdc_model_config_named); F stays 48 or 51 because the C
# config check ties n_feat to the layout.
TINY = dict(PAPER, n_blocks=2, latent=32, ffn=64, heads=4, n_coef=6, n_feat=48, gate=1,
            temb="mdm", window=16, t_his=4, t_fut=3, layout=0, dropout=0.0)
# Second fixture: no gate, HumanMAC time embedding, 4 blocks so two U-Net skips are live,
# F = 51 (the trajectory layout), head dim 8.
SMALL = dict(PAPER, n_blocks=4, latent=64, ffn=128, heads=8, n_coef=8, n_feat=51, gate=0,
             temb="humanmac", window=24, t_his=5, t_fut=4, layout=1)
CONFIGS = {"paper": PAPER, "humanmac": HUMANMAC, "tiny": TINY, "small": SMALL}

TEMB_CODE = {"humanmac": 0, "mdm": 1}


def config(name_or_dict):
    """A full config dict from a name in CONFIGS or a partial dict over PAPER."""
    if isinstance(name_or_dict, str):
        return dict(CONFIGS[name_or_dict])
    return dict(PAPER, **name_or_dict)


def metadata(cfg):
    """The safetensors __metadata__ map core/model.c reads (mdc_model_config_key)."""
    out = {}
    for k in ("n_blocks", "latent", "ffn", "heads", "n_coef", "n_feat", "gate", "skips",
              "cond", "temb", "dropout", "layout", "window", "t_his", "t_fut", "rate_hz",
              "schedule", "n_steps"):
        v = cfg[k]
        if k == "temb":
            v = TEMB_CODE[v]
        out["mdc." + k] = repr(float(v)) if k == "dropout" else str(int(v))
    return out


_ENUM_NAMES = {"temb": ["humanmac", "mdm"], "layout": ["rootrel48", "traj51"],
               "schedule": ["cosine", "linear", "sigmoid", "sqrt"]}


def config_from_metadata(meta):
    """The inverse of metadata(): accepts numbers or the names core/model.c writes
    ("mdm", "traj51", "cosine")."""
    cfg = dict(PAPER)
    for key, value in meta.items():
        if not key.startswith("mdc."):
            continue
        k = key[4:]
        if k not in cfg:
            raise ValueError(f"unknown config key {key!r}")
        if k == "dropout":
            cfg[k] = float(value)
        elif k in _ENUM_NAMES and not value.lstrip("-").isdigit():
            cfg[k] = _ENUM_NAMES[k].index(value)
        else:
            cfg[k] = int(value)
    if isinstance(cfg["temb"], int):
        cfg["temb"] = _ENUM_NAMES["temb"][cfg["temb"]]
    return cfg


def load(path):
    """An eval-mode MDCNet from a safetensors file (ours or one core/model.c saved)."""
    import safetensors_io
    tensors, meta = safetensors_io.read(path)
    net = MDCNet(config_from_metadata(meta))
    net.load_state_dict({k: torch.from_numpy(v) for k, v in tensors.items()}, strict=True)
    return net.eval()


# ------------------------------------------------------------------ time embeddings

def sinusoid_humanmac(t, dim):
    """§1.3.1: [cos(t f_i) | sin(t f_i)], f_i = exp(-ln(10000) i / (dim/2)), raw integer t.

    Computed in float64 and rounded once to float32: the exact value, so the C side can be
    held to it (the authors' float32 product t*f_i loses up to ~6e-5 at t ~ 1000)."""
    half = dim // 2
    i = torch.arange(half, dtype=torch.float64)
    freq = torch.exp(-math.log(10000.0) * i / half)
    arg = t.to(torch.float64)[:, None] * freq[None, :]
    return torch.cat([torch.cos(arg), torch.sin(arg)], dim=1).to(torch.float32)


def sinusoid_mdm(t, dim):
    """§1.10: MDM table row t: channel 2i = sin(t div_i), 2i+1 = cos(t div_i),
    div_i = exp(-2i ln(10000) / dim). Same float64-then-round policy as above."""
    i = torch.arange(0, dim, 2, dtype=torch.float64)
    div = torch.exp(-i * math.log(10000.0) / dim)
    arg = t.to(torch.float64)[:, None] * div[None, :]
    out = torch.zeros(t.shape[0], dim, dtype=torch.float64)
    out[:, 0::2] = torch.sin(arg)
    out[:, 1::2] = torch.cos(arg)
    return out.to(torch.float32)


class TimeMLP(nn.Module):
    """Linear(D, D) -> SiLU -> Linear(D, D); the Sequential indices give names .0 and .2."""

    def __init__(self, d):
        super().__init__()
        self.time_embed = nn.Sequential(nn.Linear(d, d), nn.SiLU(), nn.Linear(d, d))


# ------------------------------------------------------------------ blocks

class Stylization(nn.Module):
    """§1.4 FiLM: e = W_e SiLU(emb); u = LN(h)(1 + scale) + shift, scale = e[:D] first;
    out = W_o Dropout(SiLU(u)). Names emb_layers.1, norm, out_layers.2."""

    def __init__(self, d, p):
        super().__init__()
        self.emb_layers = nn.Sequential(nn.SiLU(), nn.Linear(d, 2 * d))
        self.norm = nn.LayerNorm(d)
        self.out_layers = nn.Sequential(nn.SiLU(), nn.Dropout(p), nn.Linear(d, d))

    def forward(self, h, emb):
        e = self.emb_layers(emb)[:, None, :]            # (B, 1, 2D)
        scale, shift = torch.chunk(e, 2, dim=2)
        return self.out_layers(self.norm(h) * (1 + scale) + shift)


class SelfAttention(nn.Module):
    """§1.4: one pre-LN shared by q, k, v; no q/k/v bias; softmax over keys; dropout on the
    probabilities; no W_o (the Stylization out-linear is the projection); residual."""

    def __init__(self, d, heads, p):
        super().__init__()
        self.heads = heads
        self.norm = nn.LayerNorm(d)
        self.query = nn.Linear(d, d, bias=False)
        self.key = nn.Linear(d, d, bias=False)
        self.value = nn.Linear(d, d, bias=False)
        self.dropout = nn.Dropout(p)
        self.proj_out = Stylization(d, p)

    def forward(self, x, emb):
        B, T, D = x.shape
        H = self.heads
        n = self.norm(x)
        q = self.query(n).view(B, T, H, D // H)
        k = self.key(n).view(B, T, H, D // H)
        v = self.value(n).view(B, T, H, D // H)
        s = torch.einsum("bnhd,bmhd->bnmh", q, k) / math.sqrt(D // H)
        a = self.dropout(torch.softmax(s, dim=2))
        y = torch.einsum("bnmh,bmhd->bnhd", a, v).reshape(B, T, D)
        return x + self.proj_out(y, emb)


class FFN(nn.Module):
    """§1.4: no pre-LN; Linear1 -> exact GELU -> Dropout -> Linear2; Stylization; residual."""

    def __init__(self, d, ffn, p):
        super().__init__()
        self.linear1 = nn.Linear(d, ffn)
        self.linear2 = nn.Linear(ffn, d)
        self.dropout = nn.Dropout(p)
        self.proj_out = Stylization(d, p)

    def forward(self, x, emb):
        y = self.linear2(self.dropout(Fn.gelu(self.linear1(x))))
        return x + self.proj_out(y, emb)


class Block(nn.Module):
    """SA then FFN. With the gate (§1.10): g = sigmoid(W_g [a; f] + b_g), out = g a + (1-g) f,
    where a and f both include their residuals and the FFN consumes a."""

    def __init__(self, cfg):
        super().__init__()
        d, p = cfg["latent"], cfg["dropout"]
        self.sa_block = SelfAttention(d, cfg["heads"], p)
        self.ffn = FFN(d, cfg["ffn"], p)
        self.gate = bool(cfg["gate"])
        if self.gate:
            self.feature_fusion_gate = nn.Sequential(nn.Linear(2 * d, d), nn.Sigmoid())

    def forward(self, h, emb):
        a = self.sa_block(h, emb)
        f = self.ffn(a, emb)
        if not self.gate:
            return f
        g = self.feature_fusion_gate(torch.cat([a, f], dim=2))
        return g * a + (1 - g) * f


# ------------------------------------------------------------------ network

class MDCNet(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        cfg = config(cfg) if not isinstance(cfg, dict) or "n_steps" not in cfg else cfg
        self.cfg = cfg
        d, K, F = cfg["latent"], cfg["n_coef"], cfg["n_feat"]
        assert d % cfg["heads"] == 0 and d % 2 == 0
        self.sequence_embedding = nn.Parameter(torch.randn(K, d))
        self.joint_embed = nn.Linear(F, d)
        if cfg["cond"]:
            self.cond_embed = nn.Linear(K * F, d)
        if cfg["temb"] == "humanmac":
            self.time_embed = nn.Sequential(nn.Linear(d, d), nn.SiLU(), nn.Linear(d, d))
        elif cfg["temb"] == "mdm":
            self.embed_timestep = TimeMLP(d)
        else:
            raise ValueError(f"temb {cfg['temb']!r}: expected 'humanmac' or 'mdm'")
        self.temporal_decoder_blocks = nn.ModuleList(Block(cfg) for _ in range(cfg["n_blocks"]))
        self.out = nn.Linear(d, F)
        self.zero_init()

    def zero_init(self):
        """§1.7: zero the output Linear, every FFN linear2 and every Stylization out-linear."""
        zero = [self.out]
        for b in self.temporal_decoder_blocks:
            zero += [b.ffn.linear2, b.sa_block.proj_out.out_layers[2],
                     b.ffn.proj_out.out_layers[2]]
        with torch.no_grad():
            for m in zero:
                m.weight.zero_()
                m.bias.zero_()

    def time_embedding(self, t):
        d, dtype = self.cfg["latent"], self.joint_embed.weight.dtype
        if self.cfg["temb"] == "humanmac":
            return self.time_embed(sinusoid_humanmac(t, d).to(dtype))
        return self.embed_timestep.time_embed(sinusoid_mdm(t, d).to(dtype))

    def forward(self, x, t, cond=None, has_cond=None, trace=None):
        """x (B, K, F), t (B,) integers, cond (B, K, F) or None, has_cond (B,) 0/1 or None.
        trace: optional dict that receives the intermediate tensors (for bisecting)."""
        B, K, F = x.shape
        emb = self.time_embedding(t)                              # (B, D)
        if trace is not None:
            trace["temb"] = emb
        if cond is not None and self.cfg["cond"]:
            c = self.cond_embed(cond.reshape(B, K * F))          # (B, D)
            if has_cond is not None:
                c = torch.where(has_cond.reshape(B, 1) != 0, c, torch.zeros_like(c))
            emb = emb + c
        if trace is not None:
            trace["emb"] = emb
        h = self.joint_embed(x) + self.sequence_embedding[None, :K, :]
        if trace is not None:
            trace["h_in"] = h
        L = len(self.temporal_decoder_blocks)
        n_skip = L // 2 if self.cfg["skips"] else 0
        saved = []
        for i, block in enumerate(self.temporal_decoder_blocks):
            if i < n_skip:
                saved.append(h)
                h = block(h, emb)
            elif i >= L - n_skip:
                h = block(h, emb) + saved.pop()
            else:
                h = block(h, emb)
            if trace is not None:
                trace[f"block{i}"] = h
        return self.out(h)


def n_params(module):
    return sum(p.numel() for p in module.parameters())


def flops(cfg, B):
    """2 x multiply-adds of every GEMM and of the attention products, for one forward at
    batch B; the formula is written out in tests/ref/README.md and matches core/model.c's
    mdc_model_forward_flops."""
    d, f, K, F, L = cfg["latent"], cfg["ffn"], cfg["n_coef"], cfg["n_feat"], cfg["n_blocks"]
    per_sample = 2 * d * d                        # time MLP
    if cfg["cond"]:
        per_sample += K * F * d                   # cond_embed
    per_sample += K * F * d + K * d * F           # joint_embed, out
    blk = 2 * (d * 2 * d)                         # two Stylization emb linears (per sample)
    blk += 3 * K * d * d                          # q, k, v
    blk += 2 * K * K * d                          # q k^T and a v
    blk += 2 * K * d * d                          # two Stylization out linears
    blk += 2 * K * d * f                          # FFN linear1, linear2
    if cfg["gate"]:
        blk += K * 2 * d * d                      # gate linear
    return 2.0 * B * (per_sample + L * blk)


def _self_check():
    torch.manual_seed(0)
    for name, want in (("paper", 16838704), ("humanmac", 28401712)):
        net = MDCNet(config(name))
        got = n_params(net)
        print(f"{name:9s} params {got:,} (want {want:,}) {'ok' if got == want else 'MISMATCH'}")
        assert got == want
    net = MDCNet(config("tiny")).eval()
    x = torch.randn(3, 6, 48)
    t = torch.tensor([1, 500, 999])
    with torch.no_grad():
        y = net(x, t, torch.randn(3, 6, 48), torch.tensor([1.0, 0.0, 1.0]))
    print(f"zero-init output max |eps| = {y.abs().max().item():.3g} (want 0)")
    assert y.abs().max().item() == 0.0
    # The two time embeddings carry the same frequencies in a different channel order.
    a = sinusoid_humanmac(t, 32)
    b = sinusoid_mdm(t, 32)
    assert torch.allclose(a[:, :16], b[:, 1::2]) and torch.allclose(a[:, 16:], b[:, 0::2])
    print("time embeddings: humanmac [cos|sin] == mdm interleaved sin/cos, permuted: ok")
    for name in ("tiny", "small"):
        assert config_from_metadata(metadata(config(name))) == config(name)
    assert config_from_metadata({"mdc.temb": "mdm", "mdc.layout": "traj51"})["temb"] == "mdm"
    print("metadata round trip: ok")
    print(f"paper forward FLOPs at batch 1: {flops(PAPER, 1) / 1e6:.1f} MFLOP")
    print("self-check ok")


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    _self_check()
