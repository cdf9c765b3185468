"""The PyTorch backend: torch tensors, torch.autograd and torchdiffeq's integrators.

``rk4`` is torchdiffeq's ``rk4`` (Kutta's 3/8 rule, the tableau in ``phbench.backend``)
stepping exactly on the requested grid; ``dopri5`` is torchdiffeq's adaptive solver;
``adjoint=True`` uses ``torchdiffeq.odeint_adjoint``.

``checkpoint_steps=S`` integrates the grid in segments of S rk4 steps, each one
``torchdiffeq.odeint`` call under the reentrant ``torch.utils.checkpoint``: a segment's
forward pass runs without a graph, and the backward pass runs it again with one from its
first state and backpropagates through it. The values are those of one call (each segment
starts from the state the previous one ended on, on the same grid). Reentrant, because the
fields take gradients inside themselves (grad H, grad V*): under the non-reentrant variant
each of those inner backward passes, already in the forward pass, recomputes its segment
up to that point (S = 5 on a 20-step rollout: more than ten times the field evaluations,
and more memory than plain backpropagation). The reentrant variant supports ``loss.backward()``
(how ``TorchOptimizer`` takes its gradients), not ``torch.autograd.grad`` of the loss. A
rollout with nothing that requires grad (a forward-only evaluation) is integrated in one
call: there is no graph to spare.

``xp`` is array_api_compat.torch with torch's fused softplus added (``TorchNamespace``).
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from phbench import (
    Backend,
    Method,
    Optimizer,
    OptimizerSettings,
    PhbenchError,
    check_method,
    hookimpl,
    tree_leaves,
    tree_map,
)

#: Above this, torch's fused softplus returns x itself: e^-40 = 4e-18 is below a unit in the
#: last place of 40 in float64 (7e-15), and e^40 = 2e17 does not overflow float32.
SOFTPLUS_THRESHOLD = 40.0


class TorchNamespace:
    """array_api_compat.torch plus ``softplus``: ``torch.nn.functional.softplus`` with
    threshold 40, one fused kernel forward and one backward, log1p(e^x) up to x = 40 and x
    above (exact to float64's rounding). Written with torch's ``where``, the generic form of
    ``phbench.nn.softplus`` took a third of the torch peer step (eager selects and their
    backward). Every other name is array_api_compat.torch's, looked up once."""

    def __init__(self, compat: Any, torch: Any) -> None:
        self._compat = compat
        self._functional = torch.nn.functional

    def softplus(self, x: Any) -> Any:
        return self._functional.softplus(x, threshold=SOFTPLUS_THRESHOLD)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        value = getattr(self._compat, name)
        setattr(self, name, value)
        return value


class TorchBackend(Backend):
    """PyTorch + torchdiffeq. Devices: ``cpu`` (default) or ``cuda[:k]`` when present."""

    name = "torch"
    library = "torch"
    supports_checkpoint_steps = True

    def __init__(self, dtype: str = "float64", device: str = "cpu") -> None:
        super().__init__(dtype, device)
        import array_api_compat.torch as compat
        import torch

        self._torch = torch
        self._torch_dtype = getattr(torch, dtype)
        self._device = _named_device(torch, device)
        self.xp = TorchNamespace(compat, torch)

    def versions(self) -> dict[str, str]:
        import torchdiffeq

        return {"torch": self._torch.__version__, "torchdiffeq": torchdiffeq.__version__}

    def asarray(self, value: Any) -> Any:
        torch = self._torch
        if isinstance(value, torch.Tensor):
            return value.to(dtype=self._torch_dtype, device=self._device)
        array = np.asarray(value)
        if not array.flags.writeable:  # a read-only view (of a JAX array, a stored table):
            array = array.copy()  # a tensor sharing its memory could write to it
        return torch.as_tensor(array, dtype=self._torch_dtype, device=self._device)

    def to_numpy(self, value: Any) -> np.ndarray:
        return value.detach().cpu().numpy()

    def grad(self, fn: Callable[[Any], Any], x: Any) -> Any:
        torch = self._torch
        create_graph = torch.is_grad_enabled()
        with torch.enable_grad():
            # without a graph to keep (forward-only work, the forward pass of a checkpointed
            # segment), x's own history is not needed: a view taken of a tensor that
            # requires grad under no_grad has requires_grad but no history to follow
            keep = create_graph and x.requires_grad
            leaf = x if keep else x.detach().requires_grad_(True)
            (gradient,) = torch.autograd.grad(fn(leaf).sum(), leaf, create_graph=create_graph)
        return gradient

    def value_and_grad(self, fn: Callable[[Any], Any], x: Any) -> tuple[Any, Any]:
        torch = self._torch
        with torch.enable_grad():
            leaf = x.detach().requires_grad_(True)
            value = fn(leaf)
            (gradient,) = torch.autograd.grad(value, leaf)
        return value.detach(), gradient

    def odeint(
        self,
        f: Callable[[Any, Any, Any], Any],
        z0: Any,
        ts: Sequence[float] | np.ndarray,
        *,
        args: Any = None,
        method: Method = "rk4",
        rtol: float = 1e-7,
        atol: float = 1e-9,
        adjoint: bool = False,
        checkpoint_steps: int | None = None,
    ) -> Any:
        import torchdiffeq

        check_method(method)
        self.check_checkpoint_steps(checkpoint_steps, method, adjoint)
        t = self.asarray(np.asarray(ts, dtype=float))

        def field(time: Any, z: Any) -> Any:
            return f(time, z, args)

        params = _tensor_leaves(args)
        graph = self._torch.is_grad_enabled() and any(x.requires_grad for x in [z0, *params])
        if checkpoint_steps is not None and graph:  # else there is no graph to spare
            return _checkpointed_rk4(field, z0, t, checkpoint_steps, params)
        if adjoint:
            return torchdiffeq.odeint_adjoint(
                field,
                z0,
                t,
                method=method,
                rtol=rtol,
                atol=atol,
                adjoint_params=tuple(params),
            )
        return torchdiffeq.odeint(field, z0, t, method=method, rtol=rtol, atol=atol)

    def jit(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        return fn

    def stop_gradient(self, x: Any) -> Any:
        return x.detach()

    def no_graph(self) -> contextlib.AbstractContextManager[Any]:
        return self._torch.no_grad()

    @classmethod
    def limit_threads(cls) -> None:
        # torch reads OMP_NUM_THREADS (set by the sweep worker) when it is imported; an
        # already imported torch is told directly, without importing it here
        torch = sys.modules.get("torch")
        if torch is not None:
            torch.set_num_threads(1)

    def parameters(self, tree: Any) -> Any:
        return tree_map(lambda leaf: self.asarray(leaf).clone().requires_grad_(True), tree)

    def optimizer(
        self,
        loss_fn: Callable[..., Any],
        params: Any,
        settings: OptimizerSettings,
        drop_rows: bool = False,
    ) -> Optimizer:
        return TorchOptimizer(loss_fn, params, settings, drop_rows)

    def key(self, seed: int) -> Any:
        generator = self._torch.Generator(device=self._device)
        generator.manual_seed(int(seed))
        return generator

    def uniform(self, key: Any, shape: tuple[int, ...], low: float, high: float) -> Any:
        sample = self._torch.rand(
            shape, generator=key, dtype=self._torch_dtype, device=self._device
        )
        return low + (high - low) * sample


class TorchOptimizer(Optimizer):
    """torch.optim.Adam / RAdam (coupled weight decay) with the loss gradient clipped to a
    global norm over every leaf (``_clip_to_global_norm``), one torch param group per
    ``settings.groups`` key (initial rate lr_g) plus one for the other leaves (lr), and
    optionally a ``LambdaLR`` scaling every group's initial rate by lr_k / lr (the cosine
    schedule of ``phbench.optim``, k clamped to ``steps``; ``CosineAnnealingLR`` has one
    floor for all groups, which would not be proportional). A step whose loss or gradient
    is not finite changes nothing (no update, no schedule step). With ``drop_rows`` such a
    step is first taken again one row at a time (B backward passes; see
    ``phbench.Optimizer``)."""

    def __init__(
        self,
        loss_fn: Callable[..., Any],
        params: Any,
        settings: OptimizerSettings,
        drop_rows: bool = False,
    ) -> None:
        import torch

        self.params = params
        self.skipped = 0
        self.dropped = 0
        self._drop_rows = drop_rows
        self._loss_fn = loss_fn
        self._clip = settings.clip
        self._leaves = tree_leaves(params)
        kind = torch.optim.Adam if settings.name == "adam" else torch.optim.RAdam
        self._optimizer = kind(
            _param_groups(params, settings), lr=settings.lr, weight_decay=settings.weight_decay
        )
        self._schedule = (
            torch.optim.lr_scheduler.LambdaLR(
                self._optimizer, lambda step: settings.learning_rate(step) / settings.lr
            )
            if settings.steps is not None
            else None
        )

    def _loss_and_grads(self, *batch: Any) -> tuple[Any, list[Any], bool]:
        """The loss, the parameters' gradients and whether all of them are finite."""
        import torch

        self._optimizer.zero_grad(set_to_none=True)
        loss = self._loss_fn(self.params, *batch)
        loss.backward()
        grads = [leaf.grad for leaf in self._leaves if leaf.grad is not None]
        finite = all(bool(torch.isfinite(value).all()) for value in [loss, *grads])
        return loss.detach(), grads, finite

    def _mean_of_finite_rows(self, *batch: Any) -> tuple[Any, bool]:
        """The loss and gradient (left in ``leaf.grad``) averaged over the rows whose own
        loss and gradient are finite, and whether there was one."""
        import torch

        first = self._leaves[0]
        total = torch.zeros((), dtype=first.dtype, device=first.device)
        sums = [torch.zeros_like(leaf) for leaf in self._leaves]
        kept = 0
        rows = tree_leaves(batch)[0].shape[0]
        for row in range(rows):
            single = tree_map(lambda array, r=row: array[r : r + 1], batch)
            loss, _, finite = self._loss_and_grads(*single)
            if not finite:
                continue
            kept += 1
            total = total + loss
            for accumulated, leaf in zip(sums, self._leaves, strict=True):
                if leaf.grad is not None:
                    accumulated += leaf.grad
        self.dropped += rows - kept
        for leaf, accumulated in zip(self._leaves, sums, strict=True):
            leaf.grad = accumulated / max(kept, 1)
        return total / max(kept, 1), kept > 0

    def step(self, *batch: Any) -> float:
        loss, _, finite = self._loss_and_grads(*batch)
        if not finite and self._drop_rows:
            kept_loss, finite = self._mean_of_finite_rows(*batch)
            loss = kept_loss if finite else loss
        if not finite:
            self.skipped += 1
            return float(loss)
        if self._clip is not None:
            _clip_to_global_norm([leaf.grad for leaf in self._leaves], self._clip)
        self._optimizer.step()
        if self._schedule is not None:
            self._schedule.step()
        return float(loss)


def _named_device(torch: Any, device: str) -> Any:
    """The torch device named ``device`` (``cpu``, ``cuda``, ``cuda:k``); a one-line
    ``PhbenchError`` for a name torch does not know or a CUDA device it does not see."""
    try:
        named = torch.device(device)
    except RuntimeError:
        raise PhbenchError(f"device {device!r} is not a torch device (cpu, cuda, cuda:k)") from None
    if named.type != "cuda":
        return named
    count = torch.cuda.device_count() if torch.cuda.is_available() else 0
    if count == 0:
        raise PhbenchError(f"device {device!r} asked for, but torch sees no CUDA device")
    if (named.index or 0) >= count:
        raise PhbenchError(f"device {device!r} asked for, but torch sees {count} CUDA device(s)")
    return named


def _checkpointed_rk4(
    field: Callable[[Any, Any], Any], z0: Any, t: Any, length: int, params: list[Any]
) -> Any:
    """z at every time of ``t`` (T,), shape (T, *z0.shape), by rk4 in segments of
    ``length`` steps, each recomputed in the backward pass (reentrant
    ``torch.utils.checkpoint``; see the module). ``params``: the tensors the field depends
    on, handed to each segment so that its states require grad; the recomputed segment's
    backward pass accumulates their gradients itself."""
    import torch
    import torchdiffeq
    from torch.utils.checkpoint import checkpoint

    def segment(z: Any, times: Any, *_: Any) -> Any:
        return torchdiffeq.odeint(field, z, times, method="rk4")

    parts, z = [z0[None]], z0
    for start, stop in segment_bounds(len(t) - 1, length):
        states = checkpoint(segment, z, t[start : stop + 1], *params, use_reentrant=True)
        parts.append(states[1:])
        z = states[-1]
    return torch.cat(parts)


def segment_bounds(steps: int, length: int) -> list[tuple[int, int]]:
    """The (first, last) grid indices of consecutive segments of ``length`` steps covering
    ``steps`` steps, the last one shorter when ``length`` does not divide ``steps``."""
    return [(start, min(start + length, steps)) for start in range(0, steps, length)]


def _clip_to_global_norm(grads: list[Any], clip: float) -> None:
    """g <- g min(1, clip / |g|) in place, |g| the norm of all of ``grads`` together (None
    for a leaf the loss does not use). As optax's ``clip_by_global_norm``; torch's
    ``clip_grad_norm_`` divides by |g| + 1e-6, a relative change of 1e-6 / |g|."""
    import torch

    present = [grad for grad in grads if grad is not None]
    if not present:
        return
    norm = torch.linalg.vector_norm(torch.stack([torch.linalg.vector_norm(g) for g in present]))
    if norm >= clip:
        for grad in present:
            grad.div_(norm).mul_(clip)


def _param_groups(params: Any, settings: OptimizerSettings) -> list[dict[str, Any]]:
    """torch param groups: the leaves under each ``settings.groups`` key at its rate, then
    the other leaves at ``settings.lr``; a group without leaves is left out."""
    settings.check_groups(params)
    named = dict(settings.groups)
    groups = [{"params": tree_leaves(params[key]), "lr": rate} for key, rate in named.items()]
    rest = [value for key, value in params.items() if key not in named] if named else params
    groups.append({"params": tree_leaves(rest)})
    return [group for group in groups if group["params"]]


def _tensor_leaves(tree: Any) -> list[Any]:
    """The tensors in a nested dict/list/tuple (or the parameters of a torch module)."""
    if tree is None:
        return []
    if isinstance(tree, dict):
        return [leaf for value in tree.values() for leaf in _tensor_leaves(value)]
    if isinstance(tree, list | tuple):
        return [leaf for value in tree for leaf in _tensor_leaves(value)]
    if hasattr(tree, "parameters") and callable(tree.parameters):
        return list(tree.parameters())
    return [tree] if getattr(tree, "requires_grad", False) else []


@hookimpl
def phbench_backends() -> list[type[Backend]]:
    return [TorchBackend]
