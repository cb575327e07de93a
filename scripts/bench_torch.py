"""PyTorch side of scripts/bench_train_vs_torch.sh: the same PSPNet as trainer::pspnet
(smp 0.3.2 PSPNet: torchvision ResNet encoder cut after layer2 (encoder depth 3, output stride
8), pyramid bins 1/2/3/6 (no BN in the 1x1 bin, conv bias there), align_corners=True upsampling,
1x1 conv to 512 + BN + ReLU, Dropout2d(0.2), 3x3 head to one logit, x8 bilinear
align_corners=True), masked per-image BCE-with-logits, Adam(betas=(0.937, 0.999)).

One measurement per process; prints the same lines as the Rust bench:
  time <what> <encoder> <median s> / peak_rss_mib <what> <encoder> <MiB> / layer ... / matmul_gflops G
Usage: python bench_torch.py MODE [--encoder resnet18|resnet34] [--batch 4] [--height 256]
       [--width 512] [--iters 3] [--threads 2]
"""
import argparse
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


class BasicBlock(nn.Module):
    def __init__(self, cin, planes, stride):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, planes, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = nn.Conv2d(planes, planes, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.downsample = None
        if stride != 1 or cin != planes:
            self.downsample = nn.Sequential(
                nn.Conv2d(cin, planes, 1, stride, bias=False), nn.BatchNorm2d(planes)
            )

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        s = x if self.downsample is None else self.downsample(x)
        return F.relu(y + s)


class PSPNet(nn.Module):
    def __init__(self, blocks, psp_ch=512, dropout=0.2):
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        layers, cin = [], 64
        for li, (n, planes) in enumerate(zip(blocks, [64, 128])):
            bl = []
            for bi in range(n):
                bl.append(BasicBlock(cin, planes, 2 if li > 0 and bi == 0 else 1))
                cin = planes
            layers.append(nn.Sequential(*bl))
        self.layer1, self.layer2 = layers
        c = cin
        self.bins = [1, 2, 3, 6]
        self.psp = nn.ModuleList()
        for b in self.bins:
            if b == 1:
                self.psp.append(nn.Sequential(nn.Conv2d(c, c // 4, 1, bias=True), nn.ReLU()))
            else:
                self.psp.append(
                    nn.Sequential(nn.Conv2d(c, c // 4, 1, bias=False), nn.BatchNorm2d(c // 4), nn.ReLU())
                )
        self.dec = nn.Sequential(nn.Conv2d(2 * c, psp_ch, 1, bias=False), nn.BatchNorm2d(psp_ch), nn.ReLU())
        self.drop = nn.Dropout2d(dropout)
        self.head = nn.Conv2d(psp_ch, 1, 3, 1, 1)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")

    def forward(self, x):
        h, w = x.shape[2:]
        y = F.max_pool2d(F.relu(self.bn1(self.conv1(x))), 3, 2, 1)
        f = self.layer2(self.layer1(y))
        fh, fw = f.shape[2:]
        xs = [
            F.interpolate(blk(F.adaptive_avg_pool2d(f, b)), size=(fh, fw), mode="bilinear", align_corners=True)
            for b, blk in zip(self.bins, self.psp)
        ]
        y = self.drop(self.dec(torch.cat(xs + [f], 1)))
        return F.interpolate(self.head(y), size=(h, w), mode="bilinear", align_corners=True)


def peak_rss_mib():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def median(v):
    v = sorted(v)
    return v[len(v) // 2]


def masked_loss(logits, target, mask):
    b = logits.shape[0]
    l = (F.binary_cross_entropy_with_logits(logits, target, reduction="none") * mask).reshape(b, -1).sum(1)
    cnt = mask.reshape(b, -1).sum(1)
    used = (cnt > 0).sum().clamp(min=1)
    return (l / cnt.clamp(min=1)).sum() / used


def inputs(a):
    g = torch.Generator().manual_seed(1)
    x = torch.rand(a.batch, 3, a.height, a.width, generator=g) * 2 - 1
    u = torch.rand(a.batch, 1, a.height, a.width, generator=g) * 2 - 1
    return x, (u >= 0).float(), (u.abs() < 0.05).float()


def main():
    p = argparse.ArgumentParser()
    p.add_argument("mode")
    p.add_argument("--encoder", default="resnet18")
    p.add_argument("--batch", type=int, default=4)
    p.add_argument("--height", type=int, default=256)
    p.add_argument("--width", type=int, default=512)
    p.add_argument("--iters", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    blocks = {"resnet18": [2, 2], "resnet34": [3, 4]}[a.encoder]
    if a.mode in ("train", "eval"):
        net = PSPNet(blocks)
        x, target, mask = inputs(a)
        times = []
        if a.mode == "train":
            net.train()
            opt = torch.optim.Adam(net.parameters(), lr=1e-3, betas=(0.937, 0.999))
            for i in range(a.iters + 1):
                t0 = time.perf_counter()
                opt.zero_grad(set_to_none=True)
                loss = masked_loss(net(x), target, mask)
                loss.backward()
                opt.step()
                loss.item()
                if i > 0:
                    times.append(time.perf_counter() - t0)
            what = "train_step"
        else:
            net.eval()
            with torch.no_grad():
                for i in range(a.iters + 1):
                    t0 = time.perf_counter()
                    net(x).sum().item()
                    if i > 0:
                        times.append(time.perf_counter() - t0)
            what = "eval_forward"
        print(f"time {what} {a.encoder} {median(times):.4f}")
        print(f"peak_rss_mib {what} {a.encoder} {peak_rss_mib():.1f}")
    elif a.mode == "layers":
        h, w, n = a.height, a.width, a.batch
        layers = [
            ("stem_7x7s2", 3, 64, 7, 2, 3, h, w, False),
            ("layer1_3x3", 64, 64, 3, 1, 1, h // 4, w // 4, True),
            ("layer2_3x3s2", 64, 128, 3, 2, 1, h // 4, w // 4, True),
            ("layer2_down_1x1s2", 64, 128, 1, 2, 0, h // 4, w // 4, True),
            ("layer2_3x3", 128, 128, 3, 1, 1, h // 8, w // 8, True),
            ("decoder_1x1", 256, 512, 1, 1, 0, h // 8, w // 8, True),
            ("head_3x3", 512, 1, 3, 1, 1, h // 8, w // 8, True),
        ]
        for name, ci, co, k, s, pd, hh, ww, needs in layers:
            x = (torch.rand(n, ci, hh, ww) * 2 - 1).requires_grad_(needs)
            wt = ((torch.rand(co, ci, k, k) * 2 - 1) * 0.05).requires_grad_()
            oh, ow = (hh + 2 * pd - k) // s + 1, (ww + 2 * pd - k) // s + 1
            g = torch.rand(n, co, oh, ow) * 2 - 1
            flops = 2.0 * n * co * oh * ow * ci * k * k
            tf, tb = [], []
            for i in range(a.iters + 1):
                t0 = time.perf_counter()
                y = F.conv2d(x, wt, stride=s, padding=pd)
                t1 = time.perf_counter()
                (y * g).sum().backward()
                t2 = time.perf_counter()
                x.grad = None
                wt.grad = None
                if i > 0:
                    tf.append(t1 - t0)
                    tb.append(t2 - t1)
            f, b = median(tf), median(tb)
            bfl = flops * (2.0 if needs else 1.0)
            print(f"layer {name} fwd_ms {f*1e3:.2f} bwd_ms {b*1e3:.2f} fwd_gflops {flops/f/1e9:.1f} bwd_gflops {bfl/b/1e9:.1f}")
        bn = nn.BatchNorm2d(64).train()
        x = (torch.rand(n, 64, h // 4, w // 4) * 2 - 1).requires_grad_()
        g = torch.rand_like(x)
        tf, tb = [], []
        for i in range(a.iters + 1):
            t0 = time.perf_counter()
            y = bn(x)
            t1 = time.perf_counter()
            (y * g).sum().backward()
            t2 = time.perf_counter()
            x.grad = None
            if i > 0:
                tf.append(t1 - t0)
                tb.append(t2 - t1)
        print(f"layer bn_layer1 fwd_ms {median(tf)*1e3:.2f} bwd_ms {median(tb)*1e3:.2f} fwd_gflops 0 bwd_gflops 0")
    elif a.mode == "matmul":
        m = 2048
        x, y = torch.rand(m, m), torch.rand(m, m)
        t = []
        for i in range(a.iters + 1):
            t0 = time.perf_counter()
            torch.mm(x, y)
            if i > 0:
                t.append(time.perf_counter() - t0)
        print(f"matmul_gflops {2.0*m**3/median(t)/1e9:.1f}")
    else:
        raise SystemExit(f"unknown mode {a.mode}")


if __name__ == "__main__":
    main()
