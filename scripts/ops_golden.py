"""Golden values for trainer/tests/ops_golden.rs (PyTorch 2.15 CPU, float64).

Inputs are deterministic formulas that the Rust test reproduces: input element i (row-major)
is sin(0.37 * i + a) * s, and every loss is sum(y * g) with g_i = cos(0.23 * i + 0.5), so the
gradients are non-trivial. Run: .venv/bin/python scripts/ops_golden.py > /tmp/golden.txt
"""
import math
import torch
import torch.nn.functional as F

torch.set_default_dtype(torch.float64)


def fill(shape, a=0.1, s=1.0):
    n = math.prod(shape)
    return torch.tensor([math.sin(0.37 * i + a) * s for i in range(n)]).reshape(shape)


def gmat(shape):
    n = math.prod(shape)
    return torch.tensor([math.cos(0.23 * i + 0.5) for i in range(n)]).reshape(shape)


def emit(name, t):
    vals = ", ".join(f"{v:.9e}" for v in t.detach().flatten().tolist())
    print(f"const {name}: [f64; {t.numel()}] = [{vals}];")


# conv: x (2,3,7,6), w (4,3,3,3); (stride, padding, dilation) in two configurations
for tag, (s, p, d) in {"A": (2, 1, 1), "B": (1, 2, 2)}.items():
    x = fill((2, 3, 7, 6)).requires_grad_()
    w = fill((4, 3, 3, 3), a=0.7, s=0.5).requires_grad_()
    y = F.conv2d(x, w, stride=s, padding=p, dilation=d)
    (y * gmat(y.shape)).sum().backward()
    emit(f"CONV_{tag}_Y", y)
    emit(f"CONV_{tag}_DX", x.grad)
    emit(f"CONV_{tag}_DW", w.grad)

# batch norm, training mode: x (2,3,4,5), weight/bias formulas, running stats start at 0/1
bn = torch.nn.BatchNorm2d(3)
with torch.no_grad():
    bn.weight.copy_(torch.tensor([1.0, 0.5, -2.0]))
    bn.bias.copy_(torch.tensor([0.0, 0.3, -0.1]))
x = (fill((2, 3, 4, 5)) * 2.0 + 0.5).requires_grad_()
y = bn(x)
(y * gmat(y.shape)).sum().backward()
emit("BN_Y", y)
emit("BN_DX", x.grad)
emit("BN_DW", bn.weight.grad)
emit("BN_DB", bn.bias.grad)
emit("BN_RM", bn.running_mean)
emit("BN_RV", bn.running_var)

# max pool 3x3 s2 p1 on (1,2,7,6) (distinct values: no ties)
x = fill((1, 2, 7, 6), a=0.3).requires_grad_()
y = F.max_pool2d(x, 3, 2, 1)
(y * gmat(y.shape)).sum().backward()
emit("MP_Y", y)
emit("MP_DX", x.grad)

# bilinear, align_corners=False: up (1,2,3,5)->(7,12) and down (1,2,5,4)->(3,3)
for tag, (ins, outs) in {"UP": ((3, 5), (7, 12)), "DOWN": ((5, 4), (3, 3))}.items():
    x = fill((1, 2) + ins, a=0.2).requires_grad_()
    y = F.interpolate(x, size=outs, mode="bilinear", align_corners=False)
    (y * gmat(y.shape)).sum().backward()
    emit(f"BI_{tag}_Y", y)
    emit(f"BI_{tag}_DX", x.grad)

# adaptive average pooling of (1,2,7,10) to 1, 2, 3, 6 bins
for o in (1, 2, 3, 6):
    x = fill((1, 2, 7, 10), a=0.4).requires_grad_()
    y = F.adaptive_avg_pool2d(x, o)
    (y * gmat(y.shape)).sum().backward()
    emit(f"AP{o}_Y", y)
    emit(f"AP{o}_DX", x.grad)
