import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from scipy.linalg import subspace_angles

from drake_synergy.synergies.basis import (
    PARADIGMATIC_JOINT_NAMES,
    SynergyBasis,
    load_synergies,
    pca,
)

SANTELLO = Path(__file__).resolve().parents[2] / "shared" / "data" / "santello"


def write_csv(path, table, header="# provenance line\n"):
    body = "\n".join(
        ",".join(repr(float(x)) for x in row) for row in np.atleast_2d(table)
    )
    path.write_text(header + body + "\n")
    return path


@pytest.fixture
def basis_data():
    rng = np.random.default_rng(0)
    return rng.normal(size=(20, 4)), rng.normal(size=20)


def test_csv_round_trip(tmp_path, basis_data):
    S, mean = basis_data
    dut = load_synergies(
        write_csv(tmp_path / "S.csv", S, header="# first\n# second\n"),
        mean_path=write_csv(tmp_path / "qm.csv", mean[np.newaxis]),
    )
    np.testing.assert_array_equal(dut.S, S)
    np.testing.assert_array_equal(dut.mean, mean)
    assert dut.joint_names == PARADIGMATIC_JOINT_NAMES
    assert (dut.n_q, dut.n_z) == (20, 4)
    assert dut.explained_variance is None
    assert dut.source.endswith("S.csv: first")
    z = np.array([0.1, -0.2, 0.3, 0.4])
    np.testing.assert_allclose(dut.positions(z), mean + S @ z, atol=1e-15)


def test_csv_without_mean_and_truncated(tmp_path, basis_data):
    S, _ = basis_data
    dut = load_synergies(write_csv(tmp_path / "S.csv", S, header=""), n=2)
    np.testing.assert_array_equal(dut.S, S[:, :2])
    np.testing.assert_array_equal(dut.mean, np.zeros(20))
    assert dut.source == str(tmp_path / "S.csv")


def test_mat_round_trip(tmp_path, basis_data):
    S, mean = basis_data
    scipy.io.savemat(tmp_path / "S_matrix.mat", {"S": S})
    for i, qm in enumerate([mean[np.newaxis], mean[:, np.newaxis]]):
        scipy.io.savemat(tmp_path / f"qm{i}.mat", {"qm": qm})
        dut = load_synergies(
            tmp_path / "S_matrix.mat", mean_path=tmp_path / f"qm{i}.mat", n=3
        )
        np.testing.assert_array_equal(dut.S, S[:, :3])
        np.testing.assert_array_equal(dut.mean, mean)


def test_other_hand_needs_joint_names(tmp_path):
    S = np.arange(12.0).reshape(6, 2)
    path = write_csv(tmp_path / "S.csv", S)
    with pytest.raises(ValueError, match="pass joint_names"):
        load_synergies(path)
    names = [f"j{i}" for i in range(6)]
    dut = load_synergies(path, joint_names=names)
    assert dut.joint_names == tuple(names)
    with pytest.raises(ValueError, match="joint_names has 5 names"):
        load_synergies(path, joint_names=names[:5])


def test_load_errors(tmp_path, basis_data):
    S, mean = basis_data
    good = write_csv(tmp_path / "S.csv", S)
    with pytest.raises(FileNotFoundError, match="path"):
        load_synergies(tmp_path / "missing.csv")
    with pytest.raises(FileNotFoundError, match="mean_path"):
        load_synergies(good, mean_path=tmp_path / "missing.csv")
    (tmp_path / "S.txt").write_text("1,2\n")
    with pytest.raises(ValueError, match=r"path must end in \.csv or \.mat"):
        load_synergies(tmp_path / "S.txt")
    bad = S.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or Inf"):
        load_synergies(write_csv(tmp_path / "nan.csv", bad))
    (tmp_path / "ragged.csv").write_text("1,2\n3\n")
    with pytest.raises(ValueError, match="not a numeric CSV"):
        load_synergies(tmp_path / "ragged.csv")
    for n in (0, 5, 2.0, True):
        with pytest.raises(ValueError, match="n must be"):
            load_synergies(good, n=n)
    with pytest.raises(ValueError, match="mean_path .* one row of 20"):
        load_synergies(
            good, mean_path=write_csv(tmp_path / "short.csv", mean[np.newaxis, :19])
        )
    with pytest.raises(ValueError, match="mean_path .* one row of 20"):
        load_synergies(
            good, mean_path=write_csv(tmp_path / "two.csv", np.ones((2, 20)))
        )
    inf_mean = mean.copy()
    inf_mean[0] = np.inf
    with pytest.raises(ValueError, match="mean_path .* NaN or Inf"):
        load_synergies(
            good, mean_path=write_csv(tmp_path / "inf.csv", inf_mean[np.newaxis])
        )
    scipy.io.savemat(tmp_path / "wrong.mat", {"T": S})
    with pytest.raises(ValueError, match=r"variable 'S', found \['T'\]"):
        load_synergies(tmp_path / "wrong.mat")
    (tmp_path / "junk.mat").write_bytes(b"not a mat file")
    with pytest.raises(ValueError, match="not a MAT file"):
        load_synergies(tmp_path / "junk.mat")


def test_basis_validation(basis_data):
    S, mean = basis_data
    names = PARADIGMATIC_JOINT_NAMES
    with pytest.raises(ValueError, match="S must have shape"):
        SynergyBasis(S=np.ones(20), mean=mean, joint_names=names)
    with pytest.raises(ValueError, match="S must be finite"):
        SynergyBasis(S=np.full((20, 2), np.inf), mean=mean, joint_names=names)
    with pytest.raises(ValueError, match=r"mean must have shape \(20,\)"):
        SynergyBasis(S=S, mean=mean[:3], joint_names=names)
    with pytest.raises(ValueError, match="joint_names must be 20 strings"):
        SynergyBasis(S=S, mean=mean, joint_names=names[:19])
    with pytest.raises(ValueError, match="unique"):
        SynergyBasis(S=S, mean=mean, joint_names=names[:19] + names[:1])
    with pytest.raises(ValueError, match="explained_variance"):
        SynergyBasis(S=S, mean=mean, joint_names=names, explained_variance=[0.5] * 4)
    dut = SynergyBasis(
        S=S, mean=mean, joint_names=names, explained_variance=[0.4, 0.3, 0.2, 0.1]
    )
    with pytest.raises(ValueError):  # read-only
        dut.S[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        dut.source = "x"
    with pytest.raises(ValueError, match=r"z must have shape \(4,\)"):
        dut.positions([1.0, 2.0])
    short = dut.truncated(2)
    np.testing.assert_array_equal(short.S, S[:, :2])
    np.testing.assert_array_equal(short.explained_variance, [0.4, 0.3])
    np.testing.assert_array_equal(short.mean, mean)
    with pytest.raises(ValueError, match=r"n must be in \[1, 4\]"):
        dut.truncated(5)


def planted_postures(seed=1, m=200, noise=0.0):
    """Postures on a planted 3-D subspace with distinct variances."""
    rng = np.random.default_rng(seed)
    basis, _ = np.linalg.qr(rng.normal(size=(20, 3)))
    Z = rng.normal(size=(m, 3)) * [3.0, 1.0, 0.3]
    mean = rng.normal(size=20)
    return mean + Z @ basis.T + noise * rng.normal(size=(m, 20)), basis, mean


def test_pca_recovers_planted_subspace():
    postures, basis, mean = planted_postures()
    dut = pca(postures, 3, source="planted")
    assert np.max(subspace_angles(dut.S, basis)) < 1e-10
    np.testing.assert_allclose(dut.S.T @ dut.S, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(dut.mean, postures.mean(axis=0), atol=1e-14)
    assert dut.explained_variance.sum() == pytest.approx(1.0, abs=1e-12)
    assert dut.source == "planted"
    # Explained variance equals the variance of the projections.
    projected = (postures - dut.mean) @ dut.S
    total = np.sum((postures - dut.mean) ** 2)
    np.testing.assert_allclose(
        dut.explained_variance, np.sum(projected**2, axis=0) / total, rtol=1e-10
    )


def test_pca_explained_variance_sorted_and_bounded():
    postures, basis, _ = planted_postures(noise=0.05)
    dut = pca(postures, 8)
    variance = dut.explained_variance
    assert np.all(np.diff(variance) <= 0.0)
    assert 0.9 < variance.sum() < 1.0
    assert np.max(subspace_angles(dut.S[:, :3], basis)) < 0.05


def test_pca_sign_rule():
    postures, _, _ = planted_postures(seed=2)
    for weights in (None, -np.ones(20), np.r_[np.zeros(10), np.ones(10)]):
        dut = pca(postures, 3, flexion_weights=weights)
        flipped = pca(2 * postures.mean(axis=0) - postures, 3, flexion_weights=weights)
        w = np.ones(20) if weights is None else weights
        assert dut.S[:, 0] @ w > 0.0
        for column in (1, 2):
            largest = np.argmax(np.abs(dut.S[:, column]))
            assert dut.S[largest, column] > 0.0
        # Mirrored data give the same (sign-fixed) basis.
        np.testing.assert_allclose(flipped.S, dut.S, atol=1e-10)


def test_pca_errors():
    postures, _, _ = planted_postures(m=5)
    with pytest.raises(ValueError, match=r"n must be in \[1, 4\]"):
        pca(postures, 5)
    with pytest.raises(ValueError, match="n must be"):
        pca(postures, 0)
    with pytest.raises(ValueError, match="m >= 2"):
        pca(postures[:1], 1)
    with pytest.raises(ValueError, match="postures must be finite"):
        pca(np.where(np.eye(5, 20) > 0, np.nan, postures), 1)
    with pytest.raises(ValueError, match="zero variance"):
        pca(np.ones((4, 20)), 1)
    with pytest.raises(ValueError, match="pass joint_names"):
        pca(postures[:, :6], 1)
    with pytest.raises(ValueError, match=r"flexion_weights must have shape \(20,\)"):
        pca(postures, 1, flexion_weights=np.ones(3))
    dut = pca(postures[:, :6], 2, joint_names=[f"j{i}" for i in range(6)])
    assert dut.n_q == 6


def test_santello_matrix_facts():
    if not (SANTELLO / "santello_S_20x15.csv").is_file():
        pytest.skip("Santello reference data not present")
    dut = load_synergies(
        SANTELLO / "santello_S_20x15.csv", mean_path=SANTELLO / "santello_qm_1x20.csv"
    )
    assert (dut.n_q, dut.n_z) == (20, 15)
    assert np.linalg.matrix_rank(dut.S) == 15
    norms = np.linalg.norm(dut.S, axis=0)
    assert np.all((norms > 0.96) & (norms < 1.28))
    middle_abd = PARADIGMATIC_JOINT_NAMES.index("middle_abd")
    np.testing.assert_array_equal(dut.S[middle_abd], 0.0)
    for finger in ("index", "middle", "ring", "little"):
        pip = PARADIGMATIC_JOINT_NAMES.index(f"{finger}_pip")
        dip = PARADIGMATIC_JOINT_NAMES.index(f"{finger}_dip")
        np.testing.assert_allclose(dut.S[dip], 2 / 3 * dut.S[pip], atol=1e-12)
        assert dut.mean[dip] == pytest.approx(2 / 3 * dut.mean[pip], abs=1e-12)
    assert dut.mean[0] < 0.0 and dut.mean[1] > np.pi / 2
    assert "SynGrasp" in dut.source
    assert load_synergies(SANTELLO / "santello_S_20x15.csv", n=2).n_z == 2
