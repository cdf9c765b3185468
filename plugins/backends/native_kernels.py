"""phbench's native CPU kernel for JAX: the weight gradient of a dense layer.

Training a layer y = x W (x: (B, k), W: (k, n)) computes three products: y = x W, the input
gradient dx = dy W^T and the weight gradient dW = x^T dy, a contraction over the batch.
XLA's CPU backend runs the last on its own dot emitter at a third to a half of its forward
rate at the controllers' 64-wide layers (42 against 81 GFLOP/s at (7680, 64) float32;
``benchmarks/README.md``, roofline), and with every weight gradient made free the peer
problem's step took 0.78x as long. ``weight_gradient.cc`` computes x^T dy as an XLA FFI
custom call: blocks of 8 x 32 (float32) or 8 x 16 (float64) outputs accumulated in
registers while the batch streams through.

``matmul(a, b)`` is ``jnp.matmul`` whose weight gradient, for a 2-D batch of rows times a
narrow 2-D weight matrix (``uses_native``), is that kernel (``dense``); every other case is
``jnp.matmul`` itself. Reverse mode, reverse over reverse (a training gradient through an
autodiff of H) and forward mode through the backward pass work (``_differentiable_dense``).

The kernel is written for CPUs with AVX-512: its 64-byte vectors are one register each, and
the 16 accumulators of a block fit in the 32 vector registers. On a CPU without AVX-512
(AVX2: 32-byte registers, 16 of them) the same code spills its accumulators to memory and
runs far below XLA's dot (``benchmarks/README.md``, "The native kernel and the CPU"), so
``matmul`` uses it only where the CPU reports ``avx512f`` (``wide_vectors``), unless
``PHBENCH_JAX_NATIVE`` says otherwise: ``1`` uses it on any CPU (its tests do), ``0``
never.

The kernel is compiled on first use with the C++ compiler ``$CXX`` (default ``g++``),
``-O3 -march=native``, against the FFI headers that jaxlib ships, into
``$PHBENCH_CACHE_DIR`` (default ``~/.cache/phbench``) under a key of the source, the jax
version, the compiler and the CPU; later processes load it from there. Without a compiler,
or with ``PHBENCH_JAX_NATIVE=0``, ``matmul`` is ``jnp.matmul`` throughout (one warning
says why when a compiler was expected).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import warnings
from functools import cache
from pathlib import Path
from typing import Any

#: Environment variable: 0 turns the native kernel off (``jnp.matmul`` throughout), 1 uses
#: it on any CPU; unset, it is used where the CPU has AVX-512 (``wide_vectors``).
NATIVE_ENV = "PHBENCH_JAX_NATIVE"
#: Environment variable: the folder the compiled kernel is kept in.
CACHE_ENV = "PHBENCH_CACHE_DIR"
SOURCE = Path(__file__).with_name("weight_gradient.cc")
#: dtype -> (FFI target name, exported symbol, floats per 64-byte vector).
TARGETS = {
    "float32": ("phbench_weight_gradient_f32", "PhbenchWeightGradientF32", 16),
    "float64": ("phbench_weight_gradient_f64", "PhbenchWeightGradientF64", 8),
}


def cache_folder() -> Path:
    """Where compiled kernels are kept: ``$PHBENCH_CACHE_DIR`` or ``~/.cache/phbench``."""
    configured = os.environ.get(CACHE_ENV)
    if configured:
        return Path(configured)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "phbench"


@cache
def wide_vectors() -> bool:
    """Whether the CPU has AVX-512 (``avx512f`` among its flags): the vector width the
    kernel is written for."""
    try:
        flags = Path("/proc/cpuinfo").read_text().split()
    except OSError:
        return False
    return "avx512f" in flags


def native_wanted() -> bool:
    """Whether ``matmul`` should take its weight gradients from the kernel: ``$PHBENCH_JAX_NATIVE``
    when it is 0 or 1, else whether the CPU has the kernel's vector width."""
    setting = os.environ.get(NATIVE_ENV, "").strip()
    return setting == "1" if setting in ("0", "1") else wide_vectors()


def _cpu_signature() -> str:
    """The CPU's model and feature flags (what ``-march=native`` compiles for)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return platform.processor() or platform.machine()
    wanted = [line for line in lines if line.startswith(("model name", "flags"))]
    return "\n".join(sorted(set(wanted)))


def build_library(compiler: str) -> Path:
    """The compiled kernel for this source, jax, compiler and CPU: built on first use
    (compiled to a file of its own, then renamed, so concurrent processes never load a
    half-written library)."""
    import jax

    key = hashlib.sha256(
        b"\0".join(
            [
                SOURCE.read_bytes(),
                jax.__version__.encode(),
                compiler.encode(),
                _cpu_signature().encode(),
            ]
        )
    ).hexdigest()[:16]
    library = cache_folder() / f"native-{key}" / "libphbench_native.so"
    if library.exists():
        return library
    library.parent.mkdir(parents=True, exist_ok=True)
    partial = library.with_name(f"build-{os.getpid()}.so")
    command = [
        compiler,
        "-std=c++17",
        "-O3",
        "-march=native",
        "-shared",
        "-fPIC",
        "-w",
        f"-I{jax.ffi.include_dir()}",
        str(SOURCE),
        "-o",
        str(partial),
    ]
    subprocess.run(command, check=True, capture_output=True, text=True)
    os.replace(partial, library)
    return library


@cache
def native_available() -> bool:
    """Whether the kernel is built and registered with XLA (once per process)."""
    if os.environ.get(NATIVE_ENV, "1").strip() == "0":
        return False
    compiler = shutil.which(os.environ.get("CXX", "g++"))
    if compiler is None:
        return False
    import jax

    try:
        library = ctypes.cdll.LoadLibrary(str(build_library(compiler)))
    except (OSError, subprocess.CalledProcessError) as error:
        detail = getattr(error, "stderr", "") or str(error)
        warnings.warn(
            f"phbench's native weight-gradient kernel did not build ({detail.strip()[:200]}); "
            f"using XLA's matmul",
            RuntimeWarning,
            stacklevel=2,
        )
        return False
    for name, symbol, _ in TARGETS.values():
        jax.ffi.register_ffi_target(
            name, jax.ffi.pycapsule(getattr(library, symbol)), platform="cpu"
        )
    return True


def native_weight_gradient(x: Any, g: Any) -> Any:
    """x^T g for x (B, k) and g (B, n) by the native kernel: shape (k, n), x's dtype (the
    kernel is built and registered here if it is not yet)."""
    import jax

    if not native_available():
        raise RuntimeError("phbench's native weight-gradient kernel is not available")

    name = TARGETS[x.dtype.name][0]
    result = jax.ShapeDtypeStruct((x.shape[1], g.shape[1]), x.dtype)
    return jax.ffi.ffi_call(name, result, vmap_method="sequential")(x, g)


@cache
def _differentiable_dense() -> Any:
    """``dense`` with its derivatives (built on first use).

    ``dense(x, w) = x @ w`` is a ``jax.custom_vjp``: its backward pass is x_bar = y_bar W^T
    and W_bar = ``weight_gradient(x, y_bar)``, the native kernel. ``weight_gradient(x, g) =
    x^T g`` is a ``jax.custom_jvp`` with the tangent dx^T g + x^T dg in jnp products, so the
    backward pass can itself be differentiated, in reverse mode (a training gradient through
    an autodiff of H) or forward mode (diffrax's adjoint checks its vector field's shapes
    with a forward-mode Jacobian of that backward pass). Forward mode through ``dense``
    itself is what a custom_vjp does not allow; nothing in phbench asks for it.
    """
    import jax

    @jax.custom_jvp
    def weight_gradient(x: Any, g: Any) -> Any:
        return native_weight_gradient(x, g)

    @weight_gradient.defjvp
    def weight_gradient_tangent(primals: Any, tangents: Any) -> tuple[Any, Any]:
        (x, g), (dx, dg) = primals, tangents
        return weight_gradient(x, g), dx.T @ g + x.T @ dg

    @jax.custom_vjp
    def dense(x: Any, w: Any) -> Any:
        return x @ w

    def dense_forward(x: Any, w: Any) -> tuple[Any, Any]:
        return x @ w, (x, w)

    def dense_backward(residuals: Any, y_bar: Any) -> tuple[Any, Any]:
        x, w = residuals
        return y_bar @ w.T, weight_gradient(x, y_bar)

    dense.defvjp(dense_forward, dense_backward)
    return dense


def dense(x: Any, w: Any) -> Any:
    """x @ w whose weight gradient in reverse mode is the native kernel."""
    return _differentiable_dense()(x, w)


#: The widest layer (k and n) the native kernel takes: wider ones, XLA's dot runs at close
#: to its forward rate and the kernel, without cache blocking over k and n, is slower.
NARROW = 128


def uses_native(a: Any, b: Any) -> bool:
    """Whether ``matmul(a, b)`` takes its weight gradient from the native kernel: 2-D operands
    of one float dtype, a narrow layer (k, n <= ``NARROW``) whose n columns are at least two
    whole vectors (at 50 columns, the columns summed one by one made it slower than XLA),
    the kernel wanted on this CPU (``native_wanted``) and available."""
    if a.ndim != 2 or b.ndim != 2 or a.dtype != b.dtype or a.dtype.name not in TARGETS:
        return False
    k, n = b.shape
    lanes = TARGETS[a.dtype.name][2]
    whole_vectors = n >= 2 * lanes and n % lanes == 0
    return whole_vectors and max(k, n) <= NARROW and native_wanted() and native_available()


def matmul(a: Any, b: Any) -> Any:
    """``jnp.matmul(a, b)``; see the module's docstring for when the weight gradient is
    native."""
    import jax.numpy as jnp

    return dense(a, b) if uses_native(a, b) else jnp.matmul(a, b)
