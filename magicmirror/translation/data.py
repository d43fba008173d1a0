"""Generated training data for the style translation (paper 5.2.1), pure and seeded.

Regular domain X: identities drawn from the pack's identity space with sparse, plausible expression
combinations from its expression space. The identity coefficients follow a heavy-tailed scale
mixture (`identity_coefficients`), not the pack's N(0, 1) prior: faces reconstructed from real
photos have coefficients of rms ~2 and up to ~7, which N(0, 1) samples almost never reach.

Caricature domain Y: other identities (a different random stream, so disjoint from X's), made
caricatures by `exaggerate` (scaled back where it would fold a triangle): the deviation from the mean face is
amplified with a global gain,
per-region gains (nose, chin, jaw, forehead, cheeks, eyes, mouth, brows) and an anisotropic
per-identity style, then curvature-driven: the difference of the Laplacian (differential
coordinates) from the mean face's is amplified, which sharpens local features the way artists
do. A base set (mostly neutral, some smiling, as the paper's 2D-caricature reconstructions are)
trains the Y VAE; an expression-augmented set (a subset of the base identities × many
expressions) carries identity labels for the identity and contrastive losses.

Expressions are put on caricatures by adding the pack's expression deltas (the pack is linear, so
this is deformation transfer's first-order approximation; real deformation transfer
(Sumner & Popović) would scale the deltas to the exaggerated local geometry).

All shapes are (m, n, 3) float32, centimetres, model frame (docs/conventions.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from magicmirror.facemodel.arkit import mirror
from magicmirror.facemodel.pack import FaceModel
from magicmirror.translation._guard import any_folded
from magicmirror.translation.hierarchy import edges_from_triangles
from magicmirror.translation.landmarks import REGION_ANCHORS


@dataclass(frozen=True)
class DomainSet:
    """vertices (m, n, 3) float32 cm; identity (m,) int32 label (-1 = none); expression (m, k) float32."""

    vertices: np.ndarray
    identity: np.ndarray
    expression: np.ndarray

    def __len__(self) -> int:
        return int(self.vertices.shape[0])


@dataclass(frozen=True)
class TranslationData:
    regular: DomainSet          # X: training
    caricature: DomainSet       # Y base set (VAE losses)
    caricature_expr: DomainSet  # Y expression-augmented set (identity losses), labelled
    regular_test: DomainSet     # held-out X identities for evaluation


@dataclass(frozen=True)
class DataConfig:
    regular_identities: int = 180
    regular_expressions: int = 58       # 180 × 58 ≈ 10,500 shapes, as in the paper
    caricature_base: int = 6000
    caricature_expr_identities: int = 1000
    caricature_expressions: int = 12
    test_identities: int = 20
    test_expressions: int = 12
    identity_wide: float = 0.6          # share of identities with a widened scale
    identity_max_scale: float = 3.5     # their per-identity scale is log-uniform in [1, this]
    fold_backoff: float = 0.8           # a caricature style that folds a triangle is scaled by this, again
    seed: int = 0


_GROUPS = {"brow": ("brow",), "eye": ("eyeBlink", "eyeSquint", "eyeWide"), "gaze": ("eyeLook",),
           "jaw": ("jaw",), "mouth": ("mouth",), "cheek": ("cheek",), "nose": ("nose",)}


def expression_groups(names: tuple[str, ...]) -> dict[str, list[int]]:
    """Group expression indices by facial area (one shape per group at a time stays plausible)."""
    groups: dict[str, list[int]] = {}
    for i, name in enumerate(names):
        g = next((k for k, prefixes in _GROUPS.items() if name.startswith(prefixes)), "other")
        groups.setdefault(g, []).append(i)
    return groups


def sample_expressions(names: tuple[str, ...], count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, k) float32 weights in [0, 1]: row 0 neutral, others 1–3 facial areas active with one
    shape each (its mirror too, 60% of the time, for symmetric expressions); `mouthClose` only
    with `jawOpen` (it is defined relative to an open jaw)."""
    k = len(names)
    index = {n: i for i, n in enumerate(names)}
    groups = [g for g in expression_groups(names).values()]
    out = np.zeros((count, k), np.float32)
    for row in range(1, count):
        for g in rng.choice(len(groups), size=min(len(groups), rng.choice([1, 2, 3], p=[.4, .4, .2])),
                            replace=False):
            i = int(rng.choice(groups[g]))
            out[row, i] = rng.uniform(0.3, 1.0)
            partner = index.get(mirror(names[i]))
            if partner is not None and partner != i and names[i][-2:] in ("_L", "_R") and rng.random() < 0.6:
                out[row, partner] = np.clip(out[row, i] + rng.normal(0, 0.1), 0.0, 1.0)
        if "mouthClose" in index and out[row, index["mouthClose"]] > 0 and "jawOpen" in index:
            out[row, index["jawOpen"]] = max(out[row, index["jawOpen"]], out[row, index["mouthClose"]])
    return out


def region_weights(model: FaceModel) -> tuple[tuple[str, ...], np.ndarray]:
    """Soft region memberships (r, n) float32 in [0, 1]: a Gaussian around each region's anchor
    landmarks on the mean face, σ = 12% of the face's height."""
    lm = model.landmark_vertices(model.neutral.astype(np.float64))
    sigma = 0.12 * float(np.ptp(model.neutral[:, 1]))
    names = tuple(REGION_ANCHORS)
    w = np.stack([
        np.exp(-np.sum((model.neutral - lm[list(REGION_ANCHORS[r])].mean(0)) ** 2, 1) / (2 * sigma**2))
        for r in names])
    return names, w.astype(np.float32)


def umbrella_laplacian(n: int, triangles: np.ndarray) -> sp.csr_matrix:
    """(n, n) L = I − D⁻¹A of the mesh graph (differential coordinates δ = L v)."""
    e = edges_from_triangles(triangles)
    a = sp.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                      shape=(n, n)).tocsr()
    deg = np.maximum(np.asarray(a.sum(1)).ravel(), 1)
    return (sp.identity(n) - sp.diags(1.0 / deg) @ a).tocsr()


@dataclass(frozen=True)
class Style:
    """A caricaturist's per-identity style: global gain, per-region gains (r,), axis gains (3,),
    curvature gain."""

    gain: float
    region_gains: np.ndarray
    axis_gains: np.ndarray
    curvature: float


def random_style(n_regions: int, rng: np.random.Generator) -> Style:
    """1–3 featured regions get large gains; the rest small ones; mild anisotropy."""
    region = rng.uniform(0.0, 0.6, n_regions)
    featured = rng.choice(n_regions, size=rng.integers(1, 4), replace=False)
    region[featured] = rng.uniform(1.0, 2.5, len(featured))
    return Style(gain=float(rng.uniform(1.6, 2.4)), region_gains=region,
                 axis_gains=rng.uniform(0.85, 1.25, 3), curvature=float(rng.uniform(0.5, 2.0)))


def exaggerate(mean: np.ndarray, shape: np.ndarray, regions: np.ndarray, laplacian: sp.csr_matrix,
               style: Style) -> np.ndarray:
    """A caricature of `shape` (n, 3) cm relative to `mean` (n, 3): the deviation scaled per vertex
    by gain + Σ region_gain·membership and per axis, plus curvature · (δ(shape) − δ(mean)) along
    the differential coordinates. Returns (n, 3) float32."""
    d = shape - mean
    g = style.gain + style.region_gains @ regions
    y = mean + g[:, None] * d * style.axis_gains
    y = y + style.curvature * (laplacian @ y - laplacian @ mean)
    return y.astype(np.float32)


def identity_coefficients(count: int, modes: int, rng: np.random.Generator, wide: float = 0.6,
                          max_scale: float = 3.5) -> np.ndarray:
    """(count, modes) float32 identity coefficients: N(0, s²) with a per-identity scale s that is 1
    (the pack's prior) for a share 1 − wide of the identities and log-uniform in [1, max_scale] for
    the others. The mixture keeps ordinary faces as common as before and covers real
    reconstructions (measured on builtin avatars built from photos: rms ~2, largest |c| ~7)."""
    scale = np.where(rng.random(count) < wide, np.exp(rng.uniform(0.0, np.log(max_scale), count)), 1.0)
    return (scale[:, None] * rng.standard_normal((count, modes))).astype(np.float32)


def scaled_style(style: Style, factor: float) -> Style:
    """The style with its exaggeration (gain − 1, region gains, anisotropy, curvature) times factor."""
    return Style(gain=1.0 + (style.gain - 1.0) * factor, region_gains=style.region_gains * factor,
                 axis_gains=1.0 + (style.axis_gains - 1.0) * factor, curvature=style.curvature * factor)


def fold_free_caricature(mean: np.ndarray, shape: np.ndarray, regions: np.ndarray, laplacian: sp.csr_matrix,
                         style: Style, triangles: np.ndarray, backoff: float = 0.8) -> np.ndarray:
    """`exaggerate` without folds: where a triangle would be folded against `shape` (n, 3) cm, the
    style's curvature is scaled back by `backoff` steps, then (curvature gone) the whole style.
    Strong gains and the curvature term flip the small triangles of the eyes and lips of the more
    distinctive faces (measured: 92% of wide-sampled base shapes had some, 12% of all triangles); a
    network trained on folded caricatures folds its outputs. The curvature goes first because it
    folds most while adding least distance from the mean (kept distance over the input's: 1.81×
    this way, 1.59× scaling the whole style at once, 2.66× folded). Returns (n, 3) float32."""
    base = np.ascontiguousarray(shape, np.float64)
    tri = np.ascontiguousarray(triangles, np.int32)
    for whole in (False, True):
        factor = 1.0
        for _ in range(20):
            trial = (scaled_style(style, factor) if whole
                     else Style(style.gain, style.region_gains, style.axis_gains, style.curvature * factor))
            y = exaggerate(mean, shape, regions, laplacian, trial)
            if not any_folded(base, np.ascontiguousarray(y, np.float64), tri):
                return y
            factor *= backoff
        style = Style(style.gain, style.region_gains, style.axis_gains, 0.0)
    return shape.astype(np.float32)


def _identity_shapes(model: FaceModel, count: int, rng: np.random.Generator, config: DataConfig) -> np.ndarray:
    coeffs = identity_coefficients(count, model.identity_modes.shape[0], rng, config.identity_wide,
                                   config.identity_max_scale)
    return model.neutral + np.tensordot(coeffs, model.identity_modes, axes=1)


def _with_expressions(neutrals: np.ndarray, model: FaceModel, per_identity: int,
                      rng: np.random.Generator) -> DomainSet:
    verts, ids, exprs = [], [], []
    for i, base in enumerate(neutrals):
        w = sample_expressions(model.expression_names, per_identity, rng)
        verts.append(base + np.tensordot(w, model.expression_modes, axes=1))
        ids.append(np.full(per_identity, i, np.int32))
        exprs.append(w)
    return DomainSet(np.concatenate(verts).astype(np.float32), np.concatenate(ids),
                     np.concatenate(exprs))


def smile_weights(model: FaceModel) -> np.ndarray:
    """(k,) float32: a laughing mouth (smile, a little jaw) where the pack names those shapes."""
    w = np.zeros(len(model.expression_names), np.float32)
    for name, value in (("mouthSmile_L", 0.8), ("mouthSmile_R", 0.8), ("jawOpen", 0.25)):
        if name in model.expression_names:
            w[model.expression_names.index(name)] = value
    return w


def caricature_neutrals(model: FaceModel, count: int, rng: np.random.Generator,
                        config: DataConfig = DataConfig()) -> np.ndarray:
    """(count, n, 3) float32 exaggerated neutral identities (sampled as X's are) with random styles."""
    _, regions = region_weights(model)
    lap = umbrella_laplacian(model.n_vertices, model.triangles)
    mean = model.neutral.astype(np.float64)
    shapes = _identity_shapes(model, count, rng, config)
    return np.stack([fold_free_caricature(mean, s, regions, lap, random_style(len(regions), rng), model.triangles,
                                          config.fold_backoff) for s in shapes])


def regular_test_set(model: FaceModel, config: DataConfig = DataConfig()) -> DomainSet:
    """The held-out X set alone: the same shapes as generate(model, config).regular_test, without
    generating the other sets."""
    rt = np.random.default_rng(np.random.SeedSequence(config.seed).spawn(4)[2])
    return _with_expressions(_identity_shapes(model, config.test_identities, rt, config), model,
                             config.test_expressions, rt)


def generate(model: FaceModel, config: DataConfig = DataConfig()) -> TranslationData:
    """All four sets. Independent random streams per set keep identities disjoint and make a set
    reproducible on its own."""
    streams = np.random.SeedSequence(config.seed).spawn(4)
    rx, ry, rt, re = (np.random.default_rng(s) for s in streams)
    regular = _with_expressions(_identity_shapes(model, config.regular_identities, rx, config), model,
                                config.regular_expressions, rx)
    test = _with_expressions(_identity_shapes(model, config.test_identities, rt, config), model,
                             config.test_expressions, rt)
    neutrals = caricature_neutrals(model, config.caricature_base, ry, config)
    smiling = ry.random(len(neutrals)) < 0.35
    w_base = np.where(smiling[:, None], smile_weights(model)[None], 0.0).astype(np.float32)
    base = DomainSet((neutrals + np.tensordot(w_base, model.expression_modes, axes=1)).astype(np.float32),
                     np.arange(len(neutrals), dtype=np.int32), w_base)
    expr = _with_expressions(neutrals[: config.caricature_expr_identities], model,
                             config.caricature_expressions, re)
    return TranslationData(regular, base, expr, test)
