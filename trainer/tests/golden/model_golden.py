# Golden values for trainer/tests/model_golden.rs (torch 2.15 CPU, smp 0.3.2, torchvision 0.29).
# Run: .venv/bin/python trainer/tests/golden/model_golden.py
# Inputs and parameters are deterministic formulas both sides compute:
#   fill(n, k)[i] = sin(0.7 i + 1.3 k + 0.5);  checksum(t) = sum_i t.flat[i] * cos(0.11 i)
# Parameter k (k-th trainable parameter in sorted-name order, buffers excluded):
#   4-D weight: fill * sqrt(3 / fan_in);  1-D "weight": 1 + 0.1 fill;  1-D "bias": 0.1 fill.
import math, warnings
warnings.filterwarnings("ignore")
import numpy as np, torch, torch.nn.functional as F
torch.set_default_dtype(torch.float64)

def fill(shape, k, scale=1.0):
    n = int(np.prod(shape))
    return torch.tensor(np.sin(0.7 * np.arange(n) + 1.3 * k + 0.5) * scale).reshape(shape)

def checksum(t):
    t = t.detach().reshape(-1).double()
    return float((t * torch.cos(0.11 * torch.arange(t.numel(), dtype=torch.float64))).sum())

def set_params(module, skip=()):
    names = sorted(n for n, _ in module.named_parameters() if not any(n.startswith(s) for s in skip))
    params = dict(module.named_parameters())
    for k, n in enumerate(names):
        p = params[n]
        if p.dim() == 4:
            v = fill(p.shape, k, math.sqrt(3.0 / (p[0].numel())))
        elif n.endswith("weight"):
            v = 1.0 + 0.1 * fill(p.shape, k)
        else:
            v = 0.1 * fill(p.shape, k)
        with torch.no_grad():
            p.copy_(v)

def show(name, v):
    print(f"{name} = {v!r}")

# 1. masked loss, mixed batch (image 0 sparse, 1 dense, 2 three pixels)
b, h, w = 3, 4, 5
x = fill((b, 1, h, w), 0) * 6.0
x.view(-1)[3] = 60.0; x.view(-1)[7] = -60.0
i = np.arange(b * h * w)
y = torch.tensor((np.cos(1.9 * i) > 0).astype(np.float64)).reshape(b, 1, h, w)
m = torch.tensor((np.sin(2.3 * i) > 0.3).astype(np.float64)).reshape(b, 1, h, w)
m[1] = 1.0; m[2] = 0.0; m[2, 0, 1, 1] = m[2, 0, 2, 3] = m[2, 0, 3, 0] = 1.0
for pw in [1.0, 2.5]:
    xx = x.clone().requires_grad_(True)
    l = F.binary_cross_entropy_with_logits(xx, y, reduction="none", pos_weight=torch.tensor(pw)) * m
    per_image = (l.sum((1, 2, 3)) / m.sum((1, 2, 3))).mean()
    pooled = l.sum() / m.sum()
    per_image.backward()
    show(f"loss_per_image_pw{pw}", float(per_image)); show(f"loss_pooled_pw{pw}", float(pooled))
    show(f"loss_grad_checksum_pw{pw}", checksum(xx.grad))

# 2. pyramid pooling module (train mode), C = 8, input (2, 8, 7, 10)
from segmentation_models_pytorch.decoders.pspnet.decoder import PSPModule
ppm = PSPModule(8, sizes=(1, 2, 3, 6)).train()
set_params(ppm)
xin = fill((2, 8, 7, 10), 100).requires_grad_(True)
out = ppm(xin)
(out.reshape(-1) * torch.cos(0.11 * torch.arange(out.numel()))).sum().backward()
show("ppm_shape", tuple(out.shape)); show("ppm_out", checksum(out)); show("ppm_out_sq", float((out ** 2).sum()))
show("ppm_grad_x", checksum(xin.grad)); show("ppm_grad_w1", checksum(ppm.blocks[1].pool[1][0].weight.grad))
show("ppm_grad_b0", checksum(ppm.blocks[0].pool[1][0].bias.grad))
show("ppm_running_mean3", checksum(ppm.blocks[3].pool[1][1].running_mean))

# 3. ResNet blocks (train mode) forward + backward
from torchvision.models.resnet import BasicBlock, Bottleneck
import torch.nn as nn
for kind, blk, cin, shape in [
    ("basic", BasicBlock(4, 8, 2, nn.Sequential(nn.Conv2d(4, 8, 1, 2, bias=False), nn.BatchNorm2d(8))), 4, (2, 4, 9, 9)),
    ("bottleneck", Bottleneck(8, 4, 2, nn.Sequential(nn.Conv2d(8, 16, 1, 2, bias=False), nn.BatchNorm2d(16))), 8, (2, 8, 9, 9)),
]:
    blk.train(); set_params(blk)
    xin = fill(shape, 200).requires_grad_(True)
    out = blk(xin)
    (out.reshape(-1) * torch.cos(0.11 * torch.arange(out.numel()))).sum().backward()
    show(f"{kind}_shape", tuple(out.shape)); show(f"{kind}_out", checksum(out))
    show(f"{kind}_grad_x", checksum(xin.grad)); show(f"{kind}_grad_conv1", checksum(blk.conv1.weight.grad))
    show(f"{kind}_grad_bn1_w", checksum(blk.bn1.weight.grad)); show(f"{kind}_grad_down", checksum(blk.downsample[0].weight.grad))
    show(f"{kind}_running_var1", checksum(blk.bn1.running_var))

# 4. Adam, 3 steps, p (6,), grad_t[i] = cos(i + t) * (t + 1)
p = torch.nn.Parameter(fill((6,), 300))
opt = torch.optim.Adam([p], lr=1e-3, betas=(0.937, 0.999), eps=1e-8)
for t in range(3):
    opt.zero_grad(); p.grad = torch.cos(torch.arange(6.0) + t) * (t + 1); opt.step()
show("adam_p", [float(v) for v in p.detach()])

# 5. whole smp PSPNet, resnet18, psp_out_channels 16, input (2, 3, 32, 48)
import segmentation_models_pytorch as smp
net = smp.PSPNet(encoder_name="resnet18", encoder_depth=3, psp_out_channels=16, psp_dropout=0.0,
                 upsampling=8, encoder_weights=None, classes=1)
set_params(net, skip=("encoder.layer3", "encoder.layer4", "encoder.fc"))
xin = fill((2, 3, 32, 48), 400)
net.eval()
with torch.no_grad():
    out = net(xin)
show("net_eval_shape", tuple(out.shape)); show("net_eval_out", checksum(out))
net.train()
out = net(xin)
(out.reshape(-1) * torch.cos(0.11 * torch.arange(out.numel()))).sum().backward()
show("net_train_out", checksum(out)); show("net_grad_conv1", checksum(net.encoder.conv1.weight.grad))
show("net_grad_head", checksum(net.segmentation_head[0].weight.grad))
