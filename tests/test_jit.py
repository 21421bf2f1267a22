"""The compiled kernels' set-up (drake_synergy.jit) and their linear algebra."""

import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import numpy as np
import pytest

import drake_synergy
from drake_synergy import linalg_kernels

PACKAGE = Path(drake_synergy.__file__).parent
RNG = np.random.default_rng(3)


def _spd(n):
    A = RNG.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


@pytest.mark.parametrize("n", [1, 4, 13])
def test_linear_algebra_kernels_match_numpy(n):
    A, b = _spd(n), RNG.normal(size=n)
    L = linalg_kernels.cholesky(A)
    np.testing.assert_allclose(L, np.linalg.cholesky(A), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        linalg_kernels.lower_inverse(L), np.linalg.inv(L), rtol=1e-10, atol=1e-12
    )
    np.testing.assert_allclose(
        linalg_kernels.cholesky_solve(L, b), np.linalg.solve(A, b), rtol=1e-10
    )
    B, C = RNG.normal(size=(n, 5)), RNG.normal(size=(n, 3))
    np.testing.assert_allclose(linalg_kernels.matmul(A, B), A @ B, rtol=1e-12)
    np.testing.assert_allclose(
        linalg_kernels.matmul_transposed(B, C), B.T @ C, rtol=1e-12, atol=1e-12
    )
    np.testing.assert_allclose(linalg_kernels.matvec(A, b), A @ b, rtol=1e-12)
    S = RNG.normal(size=(n, n))
    np.testing.assert_array_equal(linalg_kernels.symmetrize(S.copy()), 0.5 * (S + S.T))
    a, c = RNG.normal(size=3), RNG.normal(size=3)
    np.testing.assert_allclose(linalg_kernels.cross(a, c), np.cross(a, c))


def test_cross_is_numpys_bit_for_bit():
    # The s-IPC references integrate with it in place of np.cross.
    for _ in range(1000):
        a = RNG.normal(size=3) * 10.0 ** RNG.uniform(-6, 6)
        c = RNG.normal(size=3)
        np.testing.assert_array_equal(linalg_kernels.cross(a, c), np.cross(a, c))


def test_cholesky_of_an_indefinite_matrix_raises_like_numpy():
    with pytest.raises(np.linalg.LinAlgError):
        linalg_kernels.cholesky(np.diag([1.0, -1.0]))
    L = np.empty((2, 2))
    assert not linalg_kernels.cholesky_into(np.diag([1.0, 0.0]), L)


def _without_write_permissions():
    """The command prefix that runs a process unable to write where its
    permissions say so (root ignores them unless it drops the capability)."""
    if os.getuid() != 0:
        return []
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.skip("running as root without setpriv: cannot drop write rights")
    return [setpriv, "--bounding-set=-dac_override,-dac_read_search,-fowner"]


def _run_installed(script, site, cwd, prefix=(), **env_updates):
    """Runs ``script`` with the package copy under ``site`` (no NUMBA_*
    variables), from ``cwd``: not the checkout, since "python -c" imports
    from the working directory. Returns its standard output."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=str(site), **env_updates)
    result = subprocess.run(
        [*prefix, sys.executable, "-c", script],
        env=env,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_a_read_only_install_compiles_into_the_user_cache():
    root = Path(tempfile.mkdtemp(prefix="drake_synergy_ro_"))
    try:
        installed = root / "site" / "drake_synergy"
        shutil.copytree(
            PACKAGE,
            installed,
            ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"),
        )
        cache_home = root / "cache"
        cache_home.mkdir()
        for path in [installed, *installed.rglob("*")]:
            path.chmod(path.stat().st_mode & ~0o222)
        script = textwrap.dedent(
            """
            import numpy as np
            from drake_synergy import jit
            from drake_synergy.object_mapping.minimum_sphere import (
                minimum_enclosing_sphere,
            )
            center, radius = minimum_enclosing_sphere(
                np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.5, 0.0]])
            )
            print(radius, jit.numba.config.CACHE_DIR)
            """
        )
        output = _run_installed(
            script,
            root / "site",
            root,
            _without_write_permissions(),
            XDG_CACHE_HOME=str(cache_home),
        )
        radius, cache_dir = output.split()
        assert float(radius) == pytest.approx(1.0, abs=1e-15)
        assert Path(cache_dir) == cache_home / "drake_synergy" / "numba"
        assert list(Path(cache_dir).rglob("*minimum_sphere*.nbi"))
        assert not list(installed.rglob("*.nbi"))
    finally:
        for path in root.rglob("*"):
            if not path.is_symlink():
                path.chmod(path.stat().st_mode | 0o200)
        shutil.rmtree(root)


def test_disabling_the_jit_runs_the_same_functions_as_python(tmp_path):
    script = textwrap.dedent(
        """
        import numpy as np
        from drake_synergy import jit
        from drake_synergy.object_mapping import sipc_frame
        assert jit.JIT_DISABLED
        assert not hasattr(sipc_frame._object_frame_kernel, "signatures")
        tips = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.1],
                         [0.0, 1.0, 0.0]])
        print(repr(sipc_frame.object_frame(tips).R.tolist()))
        """
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    result = subprocess.run(
        [sys.executable, "-c", script],
        env=env,
        cwd=tmp_path,  # the installed package, not the checkout's folder
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    from drake_synergy.object_mapping import sipc_frame

    tips = np.array(
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.1], [0.0, 1.0, 0.0]]
    )
    compiled = sipc_frame.object_frame(tips).R
    np.testing.assert_allclose(eval(result.stdout), compiled, atol=1e-15)


def test_an_edited_kernel_module_drops_the_cached_kernels(tmp_path):
    """numba checks a cached kernel against its own file only, so after an
    edit of a module whose kernels others call, the package drops its cache
    (the stamp of the kernels' sources differs) before any kernel loads."""
    installed = tmp_path / "site" / "drake_synergy"
    shutil.copytree(PACKAGE, installed, ignore=shutil.ignore_patterns("__pycache__"))
    run_kernel = textwrap.dedent(
        """
        import numpy as np
        from drake_synergy.object_mapping.minimum_sphere import (
            minimum_enclosing_sphere,
        )
        minimum_enclosing_sphere(np.eye(3))
        """
    )

    def run(script):
        _run_installed(script, tmp_path / "site", tmp_path)

    stamp = installed / "__pycache__" / "kernel-sources.sha256"
    run(run_kernel)
    cached = list(installed.rglob("*minimum_sphere*.nbi"))
    assert cached
    first = stamp.read_text().strip()
    # Another kernel module edited, not the sphere's: numba alone would
    # keep the sphere's cache.
    with open(installed / "linalg_kernels.py", "a") as module:
        module.write("\n# edited\n")
    run("import drake_synergy.jit")
    assert not list(installed.rglob("*.nbi"))
    second = stamp.read_text().strip()
    assert second != first
    run(run_kernel)  # compiles afresh, and the cache is kept from then on
    assert list(installed.rglob("*minimum_sphere*.nbi"))
    assert stamp.read_text().strip() == second


def test_readonly_views_give_a_kernel_one_specialisation():
    import numba

    from drake_synergy.jit import JIT_DISABLED, readonly

    writable = np.arange(3.0)
    view = readonly(writable)
    assert not view.flags.writeable and np.shares_memory(view, writable)
    assert readonly(view) is view
    assert writable.flags.writeable  # the original is left writable

    @numba.njit  # as jit.kernel, without the on-disk cache
    def total(a):
        return a.sum()

    # A Drake state's value is read-only, a buffer of ours writable: through
    # readonly both are one argument type.
    state_like = np.ones(3)
    state_like.flags.writeable = False
    assert total(readonly(writable)) == 3.0 and total(readonly(state_like)) == 3.0
    if not JIT_DISABLED:
        assert len(total.signatures) == 1
