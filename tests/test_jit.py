"""bushing_pin.jit: kernels compile at their first call, give their Python function's answer, and cache on disk."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bushing_pin.jit import kernel


@kernel
def _weighted_sum(x: np.ndarray, w: np.ndarray) -> float:
    s = 0.0
    for i in range(x.shape[0]):
        s += w[i] * x[i] * x[i]
    return s


@kernel
def _norm_of_weighted(x: np.ndarray, w: np.ndarray) -> float:
    return _weighted_sum(x, w) ** 0.5  # a kernel calling a kernel


finite = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, st.integers(1, 40), elements=finite), st.floats(0.0, 10.0))
def test_compiled_matches_python_in_source_order(x: np.ndarray, scale: float) -> None:
    """No fastmath: the compiled loop sums in the source's order, so it equals the interpreted loop exactly."""
    w = np.full_like(x, scale)
    assert _weighted_sum(x, w) == _weighted_sum.py_func(x, w)
    assert _norm_of_weighted(x, w) == _weighted_sum.py_func(x, w) ** 0.5


def test_import_does_not_load_numba_and_first_call_does(tmp_path) -> None:
    """The command line's modules do not pay numba's import; a kernel's first call compiles it (then cached)."""
    module = tmp_path / "tiny_kernel.py"
    module.write_text(
        textwrap.dedent(
            """
            from bushing_pin.jit import kernel

            @kernel
            def twice(a):
                return 2.0 * a
            """
        )
    )
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(tmp_path)!r})
        import bushing_pin.cli, bushing_pin.budget.montecarlo, tiny_kernel
        assert "numba" not in sys.modules, "importing the CLI or a kernel's module loaded numba"
        assert tiny_kernel.twice(1.5) == 3.0
        assert "numba" in sys.modules
        print("ok")
        """
    )
    for _ in range(2):  # the second process loads the first one's machine code from the cache
        out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        assert out.stdout.strip() == "ok"
    assert list(tmp_path.glob("__pycache__/tiny_kernel.twice-*.nbi")), "no numba cache index beside the source"


def test_a_signal_during_compilation_waits_until_it_is_done(tmp_path) -> None:
    """SIGINT raised while numba compiles reaches the handler after the compiler lock is released, not inside LLVM."""
    module = tmp_path / "fresh_kernel.py"
    module.write_text("from bushing_pin.jit import kernel\n\n@kernel\ndef thrice(a):\n    return 3.0 * a\n")
    script = textwrap.dedent(
        f"""
        import signal, sys
        sys.path.insert(0, {str(tmp_path)!r})
        from bushing_pin.jit import _numba
        import fresh_kernel

        order = []
        signal.signal(signal.SIGINT, lambda *_: order.append("handler"))
        event = _numba().core.event

        class Interrupt(event.Listener):
            def on_start(self, _):
                signal.raise_signal(signal.SIGINT)  # Ctrl-C just as the compiler starts
                order.append("compiling")

            def on_end(self, _):
                order.append("compiled")

        event.register("numba:compile", Interrupt())
        assert fresh_kernel.thrice(2.0) == 6.0
        order.append("returned")
        assert signal.getsignal(signal.SIGINT) is not None and order[-1] == "returned"
        print(" ".join(order))
        """
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["compiling", "compiled", "handler", "returned"]
