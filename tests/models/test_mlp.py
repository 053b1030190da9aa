"""The paper's network and cost: ex4 layout, the cost by hand, and a gradient check."""

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from pickplace.models import MLP, SmallCNN, paper_cost


def test_ex4_init_and_shapes():
    g = torch.Generator().manual_seed(0)
    net = MLP(400, 25, 2, init="ex4", generator=g)
    assert net.theta1.shape == (25, 401) and net.theta2.shape == (2, 26)
    for t in (net.theta1, net.theta2):
        assert t.abs().max() <= 0.12 and t.abs().max() > 0.11  # fills the +-0.12 range
    assert net(torch.rand(7, 1, 20, 20)).shape == (7, 2)


def test_cost_matches_a_hand_computation():
    # A 2-1-2 network with known weights: compute eq. 7-8 with plain math.
    net = MLP(2, 1, 2).double()
    with torch.no_grad():
        net.theta1[:] = torch.tensor([[0.1, 0.2, -0.3]], dtype=torch.float64)
        net.theta2[:] = torch.tensor([[0.5, -1.0], [-0.2, 0.7]], dtype=torch.float64)
    x = torch.tensor([[1.0, 2.0], [0.5, -1.0]], dtype=torch.float64)
    y = torch.tensor([0, 1])
    sig = lambda v: 1 / (1 + math.exp(-v))  # noqa: E731
    j = 0.0
    for (x1, x2), label in zip(x.tolist(), y.tolist(), strict=True):
        a = sig(0.1 + 0.2 * x1 - 0.3 * x2)
        h = [sig(0.5 - 1.0 * a), sig(-0.2 + 0.7 * a)]
        t = [1.0, 0.0] if label == 0 else [0.0, 1.0]
        j += sum(
            -tk * math.log(hk) - (1 - tk) * math.log(1 - hk) for tk, hk in zip(t, h, strict=True)
        )
    lam = 1.5
    j = j / 2 + lam / (2 * 2) * (0.2**2 + 0.3**2 + 1.0**2 + 0.7**2)
    got = paper_cost(net(x), y, net.non_bias_weights(), lam).item()
    assert got == pytest.approx(j, rel=1e-12)


NAN = float("nan")
PARTIAL = torch.tensor(  # a crop of class 0; blobs that are no class; targets not known (NaN)
    [[1, 0, 0], [0, NAN, 0], [NAN, NAN, 0], [0, 0, 0], [0, 1, NAN]], dtype=torch.float64
)


@pytest.mark.parametrize("y", [torch.tensor([0, 1, 2, 0, 1]), PARTIAL], ids=["full", "masked"])
def test_gradient_check_3_5_3(y):
    """ex4's check: a 3-5-3 net, m = 5, central differences e = 1e-4, float64; with a mask of
    unknown targets too (the cost then sums only the known pairs)."""
    torch.manual_seed(0)
    net = MLP(3, 5, 3).double()
    x = torch.randn(5, 3, dtype=torch.float64)
    lam = 3.0

    def cost():
        return paper_cost(net(x), y, net.non_bias_weights(), lam)

    net.zero_grad()
    cost().backward()
    grad = torch.cat([p.grad.flatten() for p in (net.theta1, net.theta2)]).numpy()
    num = []
    e = 1e-4
    with torch.no_grad():
        for p in (net.theta1, net.theta2):
            flat = p.view(-1)
            for i in range(flat.numel()):
                old = flat[i].item()
                flat[i] = old + e
                up = cost().item()
                flat[i] = old - e
                down = cost().item()
                flat[i] = old
                num.append((up - down) / (2 * e))
    num = np.array(num)
    rel = np.linalg.norm(num - grad) / np.linalg.norm(num + grad)
    assert rel < 1e-9


def test_full_mask_is_exactly_the_old_cost_and_unknown_pairs_leave_it():
    torch.manual_seed(1)
    net = MLP(4, 3, 2).double()
    x = torch.randn(6, 4, dtype=torch.float64)
    y = torch.tensor([0, 1, 1, 0, 1, 0])
    z, w = net(x), net.non_bias_weights()
    old = (F.softplus(z) - F.one_hot(y, 2) * z).sum() / 6 + sum((v * v).sum() for v in w) / 12
    t = F.one_hot(y, 2).double()
    assert paper_cost(z, t, w, 1.0).item() == old.item()  # bit for bit, as (m, K) targets
    assert paper_cost(z, y, w, 1.0).item() == old.item()
    # Unknown pairs: the data term is the mean over the known pairs times K; lambda/(2m) stays.
    t[0, 1] = t[3, 0] = t[3, 1] = NAN
    known = ~torch.isnan(t)
    per = F.softplus(z) - torch.nan_to_num(t) * z
    want = per[known].sum() / (known.sum() / 2) + sum((v * v).sum() for v in w) / 12
    assert paper_cost(z, t, w, 1.0).item() == pytest.approx(want.item(), rel=1e-14)
    t2 = t.clone()
    t2[3] = torch.tensor([0.0, 1.0])  # a row all unknown cannot move the cost's data term
    t[3] = t2[3] = NAN
    assert paper_cost(z, t, w, 1.0).item() == paper_cost(z, t2, w, 1.0).item()


def test_cnn_takes_crops_and_flat_inputs():
    net = SmallCNN()
    x = torch.rand(4, 1, 20, 20)
    assert torch.allclose(net(x), net(x.flatten(1)))
    assert net(x).shape == (4, 2)
