"""Reference values for drl's dynamics-ensemble loss (rl/src/model_based/ensemble.rs).

A probabilistic ensemble of E MLPs (Linear-ReLU-...-Linear, PyTorch's default
init, outputs [mean | raw log-variance]) with mbrl-lib's soft log-variance
bounds and its loss: per member, the Gaussian NLL without constant or 1/2,
averaged over rows and dims, summed over members, plus
0.01 * (sum max_logvar - sum min_logvar). A deterministic ensemble's loss is
the sum over members of each member's mean squared error. Each case stores
the parameters (drl's names: "e.l.weight", "e.l.bias", "max_logvar",
"min_logvar"), every member's inputs and targets, the loss and the gradient
of every parameter, all in float64.

    python make_ensemble_nll.py > ensemble_nll.json
"""
import json
import sys

import torch
import torch.nn.functional as F

torch.manual_seed(0)
torch.set_default_dtype(torch.float64)


def case(name, members, inputs, targets, hidden, rows, probabilistic):
    outputs = targets * (2 if probabilistic else 1)
    sizes = [inputs] + hidden + [outputs]
    nets = []
    params = {}
    for e in range(members):
        layers = []
        for k, (i, o) in enumerate(zip(sizes[:-1], sizes[1:])):
            lin = torch.nn.Linear(i, o)
            layers.append(lin)
            params[f"{e}.{2 * k}.weight"] = lin.weight
            params[f"{e}.{2 * k}.bias"] = lin.bias
        nets.append(layers)
    if probabilistic:
        # Bounds moved off their initial values so their gradients matter.
        max_logvar = torch.nn.Parameter(0.5 + 0.2 * torch.randn(1, targets))
        min_logvar = torch.nn.Parameter(-10.0 + 0.2 * torch.randn(1, targets))
        params["max_logvar"] = max_logvar
        params["min_logvar"] = min_logvar
    xs = [torch.randn(rows, inputs) for _ in range(members)]
    # Targets of several scales, so both the error and the variance terms move.
    ys = [torch.randn(rows, targets) * torch.tensor([0.1, 1.0, 3.0][:targets]) for _ in range(members)]
    total = 0.0
    for layers, x, y in zip(nets, xs, ys):
        h = x
        for k, lin in enumerate(layers):
            h = lin(h)
            if k < len(layers) - 1:
                h = torch.relu(h)
        if probabilistic:
            mean, raw = h[:, :targets], h[:, targets:]
            logvar = max_logvar - F.softplus(max_logvar - raw)
            logvar = min_logvar + F.softplus(logvar - min_logvar)
            nll = ((mean - y) ** 2 * torch.exp(-logvar) + logvar).mean()
            total = total + nll
        else:
            total = total + F.mse_loss(h, y)
    if probabilistic:
        total = total + 0.01 * (max_logvar.sum() - min_logvar.sum())
    total.backward()
    return {
        "name": name,
        "members": members,
        "inputs": inputs,
        "targets": targets,
        "hidden": hidden,
        "probabilistic": probabilistic,
        "params": {k: {"shape": list(v.shape), "data": v.detach().flatten().tolist()} for k, v in params.items()},
        "member_inputs": [x.flatten().tolist() for x in xs],
        "member_targets": [y.flatten().tolist() for y in ys],
        "rows": rows,
        "loss": total.item(),
        "grads": {k: v.grad.flatten().tolist() for k, v in params.items()},
    }


cases = [
    case("probabilistic_two_members", 2, 3, 2, [5], 7, True),
    case("probabilistic_three_members_two_layers", 3, 4, 3, [6, 4], 5, True),
    case("deterministic_two_members", 2, 3, 3, [5], 6, False),
]
json.dump(
    {
        "format": "ensemble_nll",
        "format_version": 1,
        "versions": {"torch": torch.__version__, "python": sys.version.split()[0]},
        "dtype": "float64",
        "cases": cases,
    },
    sys.stdout,
)
