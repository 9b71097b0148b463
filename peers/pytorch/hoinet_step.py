"""PyTorch peer of behave-net's training step: the HoiNet architecture (crates/net/src/model.rs)
and the loss of crates/net/src/loss.rs, on a synthetic frame, timed per step (forward, backward,
Adam). Outside the build and the tests; see README.md beside this file.

    python hoinet_step.py --config lite --points 5000 20000 --threads 1 --steps 5
"""
import argparse
import statistics
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

CONFIGS = {
    # name: (resolution, channels, hidden, corr_hidden)
    "tiny": (24, [4, 8, 8, 16, 16], 32, 4),
    "lite": (64, [8, 16, 32, 32, 64], 64, 8),
    "paper": (128, [32, 64, 64, 128, 128], 256, 64),
}
PARTS = 14
DISPLACEMENT = 0.0722


class Stage(nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.a = nn.Conv3d(cin, cout, 3, padding=1)
        self.b = nn.Conv3d(cout, cout, 3, padding=1, stride=stride)
        self.norm = nn.BatchNorm3d(cout)

    def forward(self, x):
        return self.norm(F.relu(self.b(F.relu(self.a(x)))))


def decoder(cin, hidden, out, groups):
    h = hidden * groups
    return nn.Sequential(
        nn.Conv1d(cin, h, 1), nn.ReLU(),
        nn.Conv1d(h, h, 1, groups=groups), nn.ReLU(),
        nn.Conv1d(h, h, 1, groups=groups), nn.ReLU(),
        nn.Conv1d(h, out, 1, groups=groups),
    )


class HoiNet(nn.Module):
    def __init__(self, channels, hidden, corr_hidden):
        super().__init__()
        c = channels
        self.stages = nn.ModuleList(
            [Stage(2, c[0], 1)] + [Stage(c[i - 1], c[i], 2) for i in range(1, 5)])
        f = (2 + sum(c)) * 7
        self.distance = decoder(f, hidden, 2, 1)
        self.parts = decoder(f, hidden, PARTS, 1)
        self.correspondence = decoder(f, corr_hidden, 3 * PARTS, PARTS)
        self.orientation = decoder(f, hidden, 9, 1)
        d = DISPLACEMENT
        offs = [[0, 0, 0], [-d, 0, 0], [d, 0, 0], [0, -d, 0], [0, d, 0], [0, 0, -d], [0, 0, d]]
        self.register_buffer("offsets", torch.tensor(offs, dtype=torch.float32))

    def forward(self, voxels, points):
        b, n, _ = points.shape
        feats = [voxels]
        x = voxels
        for s in self.stages:
            x = s(x)
            feats.append(x)
        # [B, N, 7, 3] -> grid_sample's (x, y, z) = (W, H, D) order, align_corners as ours.
        p = (points.unsqueeze(2) + self.offsets).reshape(b, 1, 1, n * 7, 3)[..., [2, 1, 0]]
        sampled = []
        for f in feats:
            s = F.grid_sample(f, p, align_corners=True, padding_mode="zeros")  # [B, C, 1, 1, 7N]
            sampled.append(s.reshape(b, f.shape[1], n, 7).transpose(2, 3).reshape(b, -1, n))
        feat = torch.cat(sampled, 1)
        df = self.distance(feat)
        logits = self.parts(feat)
        corr = self.correspondence(feat).reshape(b, PARTS, 3, n)
        probs = torch.softmax(logits, 1).unsqueeze(2)
        corr = (corr * probs).sum(1)
        return df[:, 0], df[:, 1], logits, corr, self.orientation(feat)


def clamped_l1(p, g, clamp):
    near = (g < clamp).float()
    return (p - g).abs() * near + F.relu(clamp - p) * (1 - near)


def loss(out, t, clamp=0.2):
    dh, do, logits, corr, orient = out
    b = dh.shape[0]
    d = (clamped_l1(dh, t["dh"], clamp).sum() + clamped_l1(do, t["do"], clamp).sum()) / b
    ce = F.cross_entropy(logits, t["parts"], reduction="sum") / b * 0.1
    c = ((corr - t["corr"]) ** 2).sum() / b * 10.0
    mask = (t["do"] < 0.05).float().unsqueeze(1)
    o = (((orient - t["orient"]) ** 2) * mask).sum() / (mask.sum() * 9 + 1e-6) * 1000.0
    return d + ce + c + o


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="lite", choices=sorted(CONFIGS))
    ap.add_argument("--points", type=int, nargs="+", default=[5000, 20000])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=5)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    r, channels, hidden, corr_hidden = CONFIGS[a.config]
    net = HoiNet(channels, hidden, corr_hidden)
    net.train()
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, eps=1e-5)
    voxels = (torch.rand(1, 2, r, r, r) < 0.02).float()
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, config {a.config}")
    for n in a.points:
        points = torch.rand(1, n, 3) * 1.8 - 0.9
        t = {
            "dh": torch.rand(1, n) * 0.3,
            "do": torch.rand(1, n) * 0.3,
            "parts": torch.randint(0, PARTS, (1, n)),
            "corr": torch.rand(1, 3, n) - 0.5,
            "orient": torch.rand(1, 9, 1) * 2 - 1,
        }
        times = []
        for k in range(a.steps + 1):
            start = time.perf_counter()
            opt.zero_grad(set_to_none=True)
            loss(net(voxels, points), t).backward()
            opt.step()
            if k > 0:  # the first step warms up
                times.append(time.perf_counter() - start)
        print(f"{a.config} step, pytorch ({n // 1000}k points): median {statistics.median(times):.3f} s "
              f"over {len(times)} steps")


if __name__ == "__main__":
    main()
