"""Postural synergy bases of a hand: q = q_mean + S z.

A synergy basis maps n_z synergy activations z onto the n_q joint positions
of a hand. Bases come from files (the comma-separated tables of this
package, or the SynGrasp toolbox's `S_matrix.mat` / `qm.mat`) or from a
principal component analysis of recorded postures, as in M. Santello,
M. Flanders and J. F. Soechting, "Postural hand synergies for tool use"
(J. Neurosci. 1998).
"""

import dataclasses
import importlib.resources
import math
from pathlib import Path

import numpy as np

from drake_synergy import checks

# Joint order q1..q20 of the paradigmatic hand: thumb 1-4, then index,
# middle, ring, little with MCP abduction, MCP flexion, PIP, DIP.
PARADIGMATIC_JOINT_NAMES = (
    "thumb_1",
    "thumb_2",
    "thumb_3",
    "thumb_4",
    "index_abd",
    "index_mcp",
    "index_pip",
    "index_dip",
    "middle_abd",
    "middle_mcp",
    "middle_pip",
    "middle_dip",
    "ring_abd",
    "ring_mcp",
    "ring_pip",
    "ring_dip",
    "little_abd",
    "little_mcp",
    "little_pip",
    "little_dip",
)

# The shipped default synergies of the paradigmatic hand (drake_synergy/data,
# written by drake_synergy.synergies.grasp_postures; see data/README.md).
PARADIGMATIC_SYNERGIES_FILE = "paradigmatic_synergies.csv"
PARADIGMATIC_MEAN_FILE = "paradigmatic_mean.csv"
_EXPLAINED_VARIANCE_TAG = "explained_variance,"

# Explained-variance fractions may exceed their bounds by rounding.
_FRACTION_TOLERANCE = 1e-9


def _read_only(array):
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


@dataclasses.dataclass(frozen=True, eq=False)
class SynergyBasis:
    """A synergy basis q = mean + S z of a hand.

    Attributes:
        S: Synergy matrix, shape (n_q, n_z), one column per synergy.
        mean: Mean posture q_mean (rad), shape (n_q,).
        joint_names: The hand's joint names in the row order of S.
        explained_variance: Fraction of the total posture variance
            explained by each column, shape (n_z,), when known.
        source: Where the basis came from.
    """

    S: np.ndarray
    mean: np.ndarray
    joint_names: tuple[str, ...]
    explained_variance: np.ndarray | None = None
    source: str = ""

    def __post_init__(self):
        S = checks.nonempty_matrix(
            _read_only(self.S), "S", "(n_q, n_z) with n_q, n_z >= 1"
        )
        n_q, n_z = S.shape
        mean = checks.vector(_read_only(self.mean), "mean", n_q)
        joint_names = tuple(self.joint_names)
        if len(joint_names) != n_q or not all(
            isinstance(name, str) for name in joint_names
        ):
            raise ValueError(
                f"joint_names must be {n_q} strings (one per row of S), "
                f"got {len(joint_names)}"
            )
        if len(set(joint_names)) != n_q:
            raise ValueError("joint_names must be unique")
        object.__setattr__(self, "S", S)
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "joint_names", joint_names)
        if self.explained_variance is not None:
            variance = _read_only(self.explained_variance)
            if (
                variance.shape != (n_z,)
                or not np.all(np.isfinite(variance))
                or np.any(variance < 0.0)
                or variance.sum() > 1.0 + _FRACTION_TOLERANCE
            ):
                raise ValueError(
                    f"explained_variance must have shape ({n_z},) with "
                    "fractions >= 0 summing to <= 1"
                )
            object.__setattr__(self, "explained_variance", variance)

    @property
    def n_q(self):
        """Number of hand joints (rows of S)."""
        return self.S.shape[0]

    @property
    def n_z(self):
        """Number of synergies (columns of S)."""
        return self.S.shape[1]

    def positions(self, z):
        """Returns the joint positions q = mean + S z, shape (n_q,).

        Args:
            z: Synergy activations, shape (n_z,).
        """
        z = np.asarray(z, dtype=float)
        if z.shape != (self.n_z,):
            raise ValueError(f"z must have shape ({self.n_z},), got {z.shape}")
        return self.mean + self.S @ z

    def truncated(self, n):
        """Returns the basis of the first n synergies.

        Args:
            n: Number of synergies to keep, 1 <= n <= n_z.
        """
        _check_count(n, "n", self.n_z)
        return dataclasses.replace(
            self,
            S=self.S[:, :n],
            explained_variance=(
                None if self.explained_variance is None else self.explained_variance[:n]
            ),
        )


def _check_count(n, name, largest):
    if isinstance(n, bool) or not isinstance(n, int | np.integer):
        raise ValueError(f"{name} must be an integer, got {n!r}")
    if not 1 <= n <= largest:
        raise ValueError(f"{name} must be in [1, {largest}], got {n}")


def _read_csv(path, name):
    try:
        table = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)
    except ValueError as error:
        raise ValueError(f"{name} {path} is not a numeric CSV table: {error}") from None
    with open(path) as text:
        comments = [
            line.lstrip("#").strip() for line in text if line.lstrip().startswith("#")
        ]
    return table, (comments[0] if comments else "")


def _read_mat(path, name, variable):
    import scipy.io

    try:
        contents = scipy.io.loadmat(path)
    except Exception as error:
        raise ValueError(f"{name} {path} is not a MAT file: {error}") from None
    if variable not in contents:
        found = sorted(key for key in contents if not key.startswith("__"))
        raise ValueError(
            f"{name} {path} must hold a variable '{variable}', found {found}"
        )
    return np.atleast_2d(np.asarray(contents[variable], dtype=float)), ""


def _read_table(path, name, mat_variable):
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{name} {path} does not exist")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return _read_csv(path, name)
    if suffix == ".mat":
        return _read_mat(path, name, mat_variable)
    raise ValueError(f"{name} must end in .csv or .mat, got {path.name}")


def load_synergies(path, mean_path=None, n=None, joint_names=None):
    """Loads a synergy basis from a file.

    Formats, chosen by extension:
        * `.csv`: comma-separated, one row per joint (in the hand's joint
          order), one column per synergy; `#` lines are comments (the first
          one is kept as provenance).
        * `.mat`: a SynGrasp-style MAT file with the matrix in variable `S`
          (as in SynGrasp's `S_matrix.mat`).

    Args:
        path: Synergy matrix file.
        mean_path: Mean posture file: a one-row (or one-column) CSV, or a
            MAT file with variable `qm` (SynGrasp's `qm.mat`, 1 x n_q or
            n_q x 1). Zeros when omitted.
        n: Keep the first n synergies (all when omitted).
        joint_names: The rows' joint names; defaults to
            PARADIGMATIC_JOINT_NAMES, which requires 20 rows.

    Returns:
        The SynergyBasis (explained variance unknown).
    """
    S, comment = _read_table(path, "path", "S")
    if not np.all(np.isfinite(S)):
        raise ValueError(f"path {path} holds NaN or Inf entries")
    if joint_names is None:
        if S.shape[0] != len(PARADIGMATIC_JOINT_NAMES):
            raise ValueError(
                f"path {path} has {S.shape[0]} rows; the paradigmatic hand has "
                f"{len(PARADIGMATIC_JOINT_NAMES)} joints (pass joint_names for "
                "another hand)"
            )
        joint_names = PARADIGMATIC_JOINT_NAMES
    joint_names = tuple(joint_names)
    if len(joint_names) != S.shape[0]:
        raise ValueError(
            f"joint_names has {len(joint_names)} names but path {path} has "
            f"{S.shape[0]} rows"
        )
    if n is not None:
        _check_count(n, "n", S.shape[1])
        S = S[:, :n]
    if mean_path is None:
        mean = np.zeros(S.shape[0])
    else:
        mean_table, _ = _read_table(mean_path, "mean_path", "qm")
        if 1 not in mean_table.shape or mean_table.size != S.shape[0]:
            raise ValueError(
                f"mean_path {mean_path} must hold one row of {S.shape[0]} values, "
                f"got shape {mean_table.shape}"
            )
        if not np.all(np.isfinite(mean_table)):
            raise ValueError(f"mean_path {mean_path} holds NaN or Inf entries")
        mean = mean_table.ravel()
    source = f"{path}: {comment}" if comment else str(path)
    return SynergyBasis(S=S, mean=mean, joint_names=joint_names, source=source)


def pca(postures, n, joint_names=None, source="", flexion_weights=None):
    """Returns the first n principal components of hand postures.

    Columns are the unit-norm principal directions of the mean-centred
    postures, ordered by decreasing variance, with a deterministic sign:
    synergy 1 closes the hand with positive z, i.e.
    sum(S[:, 0] * flexion_weights) > 0; every other column has its
    largest-magnitude entry positive (the first such entry on ties).

    Args:
        postures: Joint positions, shape (m, n_q), one posture a row, m >= 2.
        n: Number of synergies, 1 <= n <= min(m - 1, n_q) (m postures span
            at most m - 1 directions about their mean).
        joint_names: Joint names; defaults to PARADIGMATIC_JOINT_NAMES,
            which requires n_q = 20.
        source: Provenance string.
        flexion_weights: Weights marking flexion joints, shape (n_q,);
            all ones when omitted.

    Returns:
        The SynergyBasis with the postures' mean and the explained-variance
        fraction of each column.
    """
    postures = checks.nonempty_matrix(
        postures, "postures", "(m, n_q) with m >= 2", min_rows=2
    )
    m, n_q = postures.shape
    _check_count(n, "n", min(m - 1, n_q))
    if joint_names is None:
        if n_q != len(PARADIGMATIC_JOINT_NAMES):
            raise ValueError(
                f"postures have {n_q} joints; pass joint_names (the default "
                f"names are the paradigmatic hand's {len(PARADIGMATIC_JOINT_NAMES)})"
            )
        joint_names = PARADIGMATIC_JOINT_NAMES
    if flexion_weights is None:
        flexion_weights = np.ones(n_q)
    flexion_weights = np.asarray(flexion_weights, dtype=float)
    if flexion_weights.shape != (n_q,) or not np.all(np.isfinite(flexion_weights)):
        raise ValueError(
            f"flexion_weights must have shape ({n_q},) and be finite, "
            f"got shape {flexion_weights.shape}"
        )
    mean = postures.mean(axis=0)
    _, singular_values, Vt = np.linalg.svd(postures - mean, full_matrices=False)
    variance = singular_values**2
    total = variance.sum()
    if not total > 0.0:
        raise ValueError("postures must not all be equal (zero variance)")
    S = Vt[:n].T.copy()
    _fix_signs(S, flexion_weights)
    return SynergyBasis(
        S=S,
        mean=mean,
        joint_names=tuple(joint_names),
        explained_variance=variance[:n] / total,
        source=source,
    )


def _fix_signs(S, flexion_weights):
    """Signs the columns of S in place (see `pca`)."""
    for column in range(S.shape[1]):
        closing = float(S[:, column] @ flexion_weights) if column == 0 else 0.0
        if column == 0 and not math.isclose(closing, 0.0, abs_tol=1e-12):
            sign = math.copysign(1.0, closing)
        else:
            sign = math.copysign(1.0, S[np.argmax(np.abs(S[:, column])), column])
        S[:, column] *= sign


def _shipped_data_file(name):
    installed = Path(str(importlib.resources.files("drake_synergy"))) / "data" / name
    if installed.is_file():
        return installed
    # A source checkout on PYTHONPATH: the same folder beside this module.
    return Path(__file__).resolve().parents[1] / "data" / name


def _comment_lines(path):
    with open(path) as text:
        return [
            line.strip().lstrip("#").strip()
            for line in text
            if line.lstrip().startswith("#")
        ]


def default_paradigmatic(n=2):
    """Returns the package's own postural synergies of the paradigmatic hand.

    They are the principal components of 36 grasp postures of the
    paradigmatic hand model (spheres, cylinders, pinch, tripod and lateral
    grips; DIP = 2/3 PIP), solved by `drake_synergy.synergies.grasp_postures` and
    shipped in `drake_synergy/data` (see its README.md). Positive activation
    of synergy 1 closes the hand.

    Args:
        n: Number of synergies, 1 <= n <= the number shipped (16).

    Returns:
        The SynergyBasis of the first n synergies, with their explained
        variance (fractions of the posture set's total variance).
    """
    path = _shipped_data_file(PARADIGMATIC_SYNERGIES_FILE)
    mean_path = _shipped_data_file(PARADIGMATIC_MEAN_FILE)
    basis = load_synergies(path, mean_path=mean_path)
    _check_count(n, "n", basis.n_z)
    comments = _comment_lines(path)
    tagged = [c for c in comments if c.startswith(_EXPLAINED_VARIANCE_TAG)]
    if not tagged:
        raise ValueError(f"{path} lacks its '# {_EXPLAINED_VARIANCE_TAG}...' line")
    variance = [float(v) for v in tagged[0][len(_EXPLAINED_VARIANCE_TAG) :].split(",")]
    return dataclasses.replace(
        basis, explained_variance=variance, source=comments[0]
    ).truncated(n)


def default_paradigmatic_size():
    """How many synergies the shipped default basis has."""
    return load_synergies(_shipped_data_file(PARADIGMATIC_SYNERGIES_FILE)).n_z
