"""Named shape styles of the caricature (issue 16): how a person's neutral face becomes theirs.

A style is a per-vertex linear operator on the person's own deviation from the mean face plus a
small change common to everyone:

    c(b) = mean + d + (A − 1) ⊙ P d + m,   d = b − mean,

A (n, 3) per-vertex, per-axis gains, m (n, 3) cm, P the least-squares projection onto the pack's
identity modes. So what makes a face distinctive (a big nose, a wide jaw) is what grows, and two
people stay as different as they were, only more so. What the identity space says about the
person is exaggerated; the fine residual a reconstruction adds (about a tenth of a photo avatar's
deviation) is kept as it is: on the 14 multiview fixture avatars, exaggerating the whole deviation
folds a triangle sooner, and the clean back-off (safe_caricature) kept 60 % of the style on average
(1.64× along the deviation), against 79 % (1.83×) with the projection.

The gains and the common change of `classic` follow how
artists exaggerate, measured on 2D caricatures (magicmirror/data/caricature/artist_statistics.json,
docs/caricature-statistics.md): the regions whose lengths spread most across caricatures (eyes,
mouth, cheeks) get the largest gains, and the shifts caricatures share (a shorter chin, a taller
forehead) are the common change. The other styles re-weight the same operator (axis and region
gains) and bring their own common change (a longer or wider face, a big head with a small chin).

A style adds one vector and one compiled clean test per frame: Translator computes c(b0) once per
session and adds a fixed offset to the network's output (magicmirror.translation.serving). Shapes are (n, 3) float32
centimetres in the model frame (docs/conventions.md).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from magicmirror.errors import InputError
from magicmirror.facemodel.arkit import mirror
from magicmirror.translation.smoothing import MAX_EDGE_RATIO, edge_limit, failing_vertices, fold_limit

ARTIST_STATISTICS = Path(__file__).resolve().parents[1] / "data" / "caricature" / "artist_statistics.json"
AXES = {"x": 0, "y": 1}
DEFAULT_STYLE = "classic"


@dataclass(frozen=True)
class ShapeStyle:
    """gain: the deviation's exaggeration (1: none); axis_gains (x, y, z) and region_gains
    {region: factor} scale gain − 1; common {measure: log-ratio} are length changes given to
    everyone (a measure as in the artist statistics: a landmark pair along an axis); common_scale
    multiplies the artists' measured shifts (classic: 1, others 0 or less)."""

    name: str
    description: str
    gain: float = 2.0
    axis_gains: tuple[float, float, float] = (1.0, 1.0, 1.0)
    region_gains: dict[str, float] = field(default_factory=dict)
    artist_regions: bool = False
    common: dict[str, float] = field(default_factory=dict)
    common_scale: float = 0.0


STYLES: dict[str, ShapeStyle] = {s.name: s for s in (
    ShapeStyle("classic", "the artists' style: the person's own deviation doubled, most in the regions caricatures "
               "spread most (eyes, mouth, cheeks), with the shifts caricatures share (shorter chin, taller forehead)",
               gain=2.0, artist_regions=True, common_scale=1.0),
    ShapeStyle("long_face", "vertical features exaggerated most, the face drawn out lengthwise",
               gain=2.0, axis_gains=(0.3, 2.0, 1.0),
               common={"face_height": 0.06, "forehead_height": 0.05, "chin_length": 0.05}),
    ShapeStyle("wide_face", "horizontal features exaggerated most, a broader, squatter face",
               gain=2.0, axis_gains=(2.0, 0.3, 1.0),
               common={"face_width": 0.06, "jaw_width": 0.08, "mouth_width": 0.05, "face_height": -0.04}),
    # big_head's look is its common change; the person's deviation is exaggerated everywhere (damping
    # the chin, jaw, mouth and nose deviations instead found 4 of the 14 photo avatars by plain nearest
    # neighbour) and hardly in depth, the least certain part of a face reconstructed from photos
    # (a depth axis gain of 1.5 found 3 of 14; 0.15 finds all 14 and sets the style furthest from classic).
    ShapeStyle("big_head", "big head, small chin: a taller forehead, shorter chin, narrower jaw and bigger eyes, "
               "the person's own deviations exaggerated most in the face's plane",
               gain=2.5, axis_gains=(1.0, 1.0, 0.15),
               common={"forehead_height": 0.60, "chin_length": -0.675, "jaw_width": -0.27, "eye_height": 0.27,
                       "eye_width": 0.15}),
)}


def style_names() -> tuple[str, ...]:
    return tuple(STYLES)


def get_style(name: str) -> ShapeStyle:
    """The named preset; InputError naming the choices otherwise."""
    try:
        return STYLES[name]
    except KeyError:
        raise InputError(f"shape style {name!r}: must be one of {', '.join(STYLES)}") from None


@lru_cache(maxsize=1)
def artist_statistics() -> dict:
    """The measured facts (bench/caricature_statistics.py): per measure its region, axis, landmark
    pairs, common log-ratio shift, spread and pair slope."""
    return json.loads(ARTIST_STATISTICS.read_text())


def artist_region_gains(stats: dict) -> dict[str, float]:
    """{region: factor} from the caricatures' per-measure spread × pair slope (geometric means per
    region, normalised to a geometric mean of 1 over regions, clipped to [0.5, 1.6])."""
    per_region: dict[str, list[float]] = {}
    for m in stats["statistics"]["caricatures"].values():
        per_region.setdefault(m["region"], []).append(0.5 * np.log(max(m["spread"] * m["pair_slope"], 1e-3)))
    logs = {r: float(np.mean(v)) for r, v in per_region.items() if r != "face"}
    centre = float(np.mean(list(logs.values())))
    return {r: float(np.clip(np.exp(v - centre), 0.5, 1.6)) for r, v in logs.items()}


def style_summary(name: str) -> dict:
    """What `magicmirror styles --json` lists for a style."""
    s = get_style(name)
    return {"name": s.name, "description": s.description, "gain": s.gain, "axis_gains": list(s.axis_gains),
            "region_gains": artist_region_gains(artist_statistics()) if s.artist_regions else s.region_gains,
            "common": common_targets(s, artist_statistics()), "default": s.name == DEFAULT_STYLE}


def common_targets(style: ShapeStyle, stats: dict) -> dict[str, float]:
    """{measure: log-ratio} the style's common change aims at: the artists' shifts × common_scale,
    plus the style's own."""
    out = {k: style.common_scale * m["common"] for k, m in stats["statistics"]["caricatures"].items()
           if style.common_scale}
    for k, v in style.common.items():
        out[k] = out.get(k, 0.0) + v
    return out


@dataclass(frozen=True)
class StyleOperator:
    """c(b) = mean + d + (gain − 1) ⊙ P d + common for one style on one mesh: mean, gain and
    common (n, 3) float32 (gain unitless, the others cm); modes (k, n, 3) the identity modes P
    projects onto (None: P = identity); smoothing (n, n) the spatial smoothing of the change
    c(b) − b (None: none; see style_smoothing)."""

    mean: np.ndarray
    gain: np.ndarray
    common: np.ndarray
    modes: np.ndarray | None = None
    smoothing: sp.csr_matrix | None = None

    def identity_part(self, deviation: np.ndarray) -> np.ndarray:
        """P d: (n, 3) deviation -> its least-squares fit by the identity modes, (n, 3) float64."""
        d = np.asarray(deviation, np.float64)
        if self.modes is None:
            return d
        basis = self.modes.reshape(len(self.modes), -1).T.astype(np.float64)
        coefficients = np.linalg.lstsq(basis, d.ravel(), rcond=None)[0]
        return (basis @ coefficients).reshape(d.shape)

    def __call__(self, neutral: np.ndarray) -> np.ndarray:
        """(n, 3) cm neutral face -> (n, 3) float32 its caricature at strength 1."""
        d = np.asarray(neutral, np.float64) - self.mean
        change = (self.gain - 1.0) * self.identity_part(d) + self.common
        if self.smoothing is not None:
            change = self.smoothing @ change
        return (self.mean + d + change).astype(np.float32)


# A fine mesh's thin parts (ICT-FaceKit's ears, nostrils and inner lips: triangles of ~0.003 cm²
# against a median 0.03) fold under a doubled identity deviation long before the face's coarse
# shape is exaggerated: on 12 generated ICT identities the clean back-off kept 16 % of the classic
# style (1.15× along the person's own deviation). The change c(b) − b smoothed in space, a Gaussian
# of σ = 0.8 cm over the mean face's vertices (which also moves an ear's front and back, or a lip's
# two sides, together), kept 83 % (1.79×); σ = 0.4 cm kept 74 %, pooling to the networks' 589-vertex
# level and back 56 %. Meshes as coarse as the builtin's (edges ~0.5-1 cm) are not smoothed.
STYLE_SMOOTHING_CM = 0.8
SMOOTHED_ABOVE_VERTICES = 1000


def style_smoothing(mean: np.ndarray, sigma_cm: float) -> sp.csr_matrix:
    """(n, n) row-normalised Gaussian weights of σ = sigma_cm between the (n, 3) cm mean face's
    vertices, cut at 2.5 σ (ICT: ~350 neighbours a vertex, built in ~0.7 s)."""
    pts = np.asarray(mean, np.float64)
    pairs = cKDTree(pts).query_pairs(2.5 * sigma_cm, output_type="ndarray")
    i = np.r_[pairs[:, 0], pairs[:, 1], np.arange(len(pts))]
    j = np.r_[pairs[:, 1], pairs[:, 0], np.arange(len(pts))]
    w = np.exp(-((pts[i] - pts[j]) ** 2).sum(1) / (2.0 * sigma_cm**2))
    weights = sp.csr_matrix((w, (i, j)), shape=(len(pts), len(pts)))
    return (sp.diags(1.0 / np.asarray(weights.sum(1)).ravel()) @ weights).tocsr()


def _normalised(regions: np.ndarray) -> np.ndarray:
    """Region memberships (r, n) scaled so that they sum to at most 1 at every vertex."""
    return regions / np.maximum(regions.sum(0, keepdims=True), 1.0)


def vertex_gains(style: ShapeStyle, names: tuple[str, ...], regions: np.ndarray, stats: dict) -> np.ndarray:
    """(n, 3) float32: 1 + (gain − 1) · axis gain · (1 + Σ_r w_r (k_r − 1)), w the normalised
    memberships (r, n) of `names`, k the style's region gains (the artists' for classic)."""
    k = artist_region_gains(stats) if style.artist_regions else style.region_gains
    factors = np.array([k.get(r, 1.0) for r in names], np.float64)
    per_vertex = 1.0 + (factors - 1.0) @ _normalised(regions)
    return (1.0 + (style.gain - 1.0) * per_vertex[:, None] * np.asarray(style.axis_gains)[None]).astype(np.float32)


def measure_lengths(landmarks: np.ndarray, measures: list[dict]) -> np.ndarray:
    """(..., 468, 3) landmarks -> (..., k) frontal (x, y) lengths of the measures (pairs averaged)."""
    return np.stack([np.mean([np.linalg.norm(landmarks[..., a, :2] - landmarks[..., b, :2], axis=-1)
                              for a, b in m["landmarks"]], axis=0) for m in measures], -1)


def _scaling_fields(mean: np.ndarray, landmarks: np.ndarray, measures: list[dict]) -> np.ndarray:
    """(k, n, 3) displacement per unit scale of each measure: the vertices near the measure's
    landmark pairs (a Gaussian, σ = 0.75 × the pair's length) scaled along its axis about the pair's
    midpoint (widths) or its first landmark (heights: a chin grows away from the lip)."""
    fields = np.zeros((len(measures), *mean.shape))
    for i, m in enumerate(measures):
        axis = AXES[m["axis"]]
        for a, b in m["landmarks"]:
            pa, pb = landmarks[a], landmarks[b]
            mid, length = 0.5 * (pa + pb), np.linalg.norm(pa[:2] - pb[:2])
            centre = mid if m["axis"] == "x" else pa
            w = np.exp(-((mean - mid) ** 2).sum(1) / (2 * (0.75 * length) ** 2))
            fields[i, :, axis] += w * (mean[:, axis] - centre[axis]) / len(m["landmarks"])
    return fields


def common_change(mean: np.ndarray, landmark_vertices, targets: dict[str, float], stats: dict) -> np.ndarray:
    """(n, 3) float32 cm: the smooth displacement of the mean face whose frontal measures' log-ratios
    are `targets`: damped Gauss-Newton (4 steps from zero) on the amounts of the scaling fields. The
    damping matters: measures share landmarks (eye width and spacing, chin and face height), and an
    undamped solve meets them with fields that cancel out (2 cm rms for 5 % changes).
    landmark_vertices maps (n, 3) vertices to (468, 3) landmarks."""
    if not targets:
        return np.zeros_like(mean, dtype=np.float32)
    every = stats["statistics"]["caricatures"]
    measures = [every[k] for k in targets]
    goal = np.array(list(targets.values()))
    fields = _scaling_fields(mean, landmark_vertices(mean), measures)
    base = np.log(measure_lengths(landmark_vertices(mean), measures))
    amounts = np.zeros_like(goal)
    for _ in range(4):
        def realised(a: np.ndarray) -> np.ndarray:
            return np.log(measure_lengths(landmark_vertices(mean + np.tensordot(a, fields, 1)), measures)) - base
        now = realised(amounts)
        jac = np.stack([(realised(amounts + 1e-4 * e) - now) / 1e-4 for e in np.eye(len(amounts))], 1)
        normal = jac.T @ jac
        damping = 0.05 * np.trace(normal) / len(goal) * np.eye(len(goal))
        amounts = amounts + np.linalg.solve(normal + damping, jac.T @ (goal - now))
    return np.tensordot(amounts, fields, 1).astype(np.float32)


def style_operator(style: ShapeStyle, mean: np.ndarray, region_names: tuple[str, ...], regions: np.ndarray,
                   landmark_vertices, stats: dict, gain_scale: float = 1.0) -> StyleOperator:
    """The style's operator on a mesh: mean (n, 3) cm, its soft regions (r, n) (data.region_weights);
    gain_scale multiplies the style's exaggeration gain − 1 (identity_gain_scale)."""
    mean = np.asarray(mean, np.float64)
    scaled = replace(style, gain=1.0 + (style.gain - 1.0) * gain_scale)
    return StyleOperator(mean.astype(np.float32), vertex_gains(scaled, region_names, regions, stats),
                         common_change(mean, landmark_vertices, common_targets(style, stats), stats))


def style_arrays(mean: np.ndarray, region_names: tuple[str, ...], regions: np.ndarray, landmark_vertices,
                 stats: dict, identity_modes: np.ndarray, gain_scale: float = 1.0) -> dict[str, np.ndarray]:
    """Every style's operator as arrays (what a weights folder's styles.npz holds): mean (n, 3),
    identity_modes (k, n, 3), gain_<style> and common_<style> (n, 3) float32, and for a fine mesh
    smoothing_cm (the σ of style_smoothing)."""
    out = {"mean": np.asarray(mean, np.float32), "identity_modes": np.asarray(identity_modes, np.float32)}
    if len(out["mean"]) > SMOOTHED_ABOVE_VERTICES:
        out["smoothing_cm"] = np.array(STYLE_SMOOTHING_CM, np.float32)
    for name, style in STYLES.items():
        op = style_operator(style, mean, region_names, regions, landmark_vertices, stats, gain_scale)
        out[f"gain_{name}"], out[f"common_{name}"] = op.gain, op.common
    return out


def identity_spread(model) -> float:
    """How far the pack's people lie from its mean face: the RMS landmark deviation of an identity
    with unit coefficients on every mode (the packs' priors are N(0, 1)) over the inter-ocular
    distance (outer corners 33, 263). Builtin 0.090; ICT-FaceKit 0.046."""
    mean = np.asarray(model.neutral, np.float64)
    lm = model.landmark_vertices(mean)
    modes = np.stack([model.landmark_vertices(mean + m) - lm for m in np.asarray(model.identity_modes, np.float64)])
    return float(np.sqrt((modes**2).sum(-1).sum(0).mean()) / np.linalg.norm(lm[33] - lm[263]))


def identity_gain_scale(model) -> float:
    """The factor on a style's exaggeration (gain − 1) for this pack: the builtin pack's identity
    spread over this pack's (1 for the builtin). The styles were set on the builtin pack, whose
    people spread about twice as far from the mean as ICT-FaceKit's (identity_spread): with the
    same gain an ICT face's own deviation grew half as much beside the same common change, which
    was then 52-65 % of the change in three of the four styles (bench.caricature --face-model ict)."""
    from magicmirror.facemodel import load_builtin

    return 1.0 if model.name == "builtin" else identity_spread(load_builtin()) / identity_spread(model)


def model_style_arrays(model) -> dict[str, np.ndarray]:
    """style_arrays for a FaceModel (its mean face, soft regions and landmarks), the exaggeration
    scaled to the pack's identity spread (identity_gain_scale)."""
    from magicmirror.translation.data import region_weights

    names, regions = region_weights(model)
    arrays = style_arrays(model.neutral, names, regions,
                          lambda v: model.landmark_vertices(np.asarray(v, np.float64)), artist_statistics(),
                          model.identity_modes, identity_gain_scale(model))
    if model.n_vertices > SMOOTHED_ABOVE_VERTICES:
        arrays["expression_probes"] = expression_probes(model.expression_modes, model.expression_names)
    return arrays


def expression_probes(modes: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """(p, n, 3) float16 cm: the pack's expression deltas at full weight, each alone, each
    left/right pair together (both lids shut, both corners pulled) and the open jaw with each mouth
    shape (an open smile): the extremes a session's identity change must stay clean on
    (expression_safe). float16 keeps the file small; a probe only has to say where a fold would be."""
    index = {n: i for i, n in enumerate(names)}
    pairs = sorted({tuple(sorted((i, index[mirror(n)]))) for n, i in index.items()
                    if mirror(n) in index and mirror(n) != n})
    if "jawOpen" in index:
        pairs += [(index["jawOpen"], i) for n, i in index.items() if n.startswith("mouth")]
    modes = np.asarray(modes, np.float32)
    return np.concatenate([modes, np.stack([modes[i] + modes[j] for i, j in pairs])]).astype(np.float16)


def operators_from_arrays(arrays: dict[str, np.ndarray]) -> dict[str, StyleOperator]:
    """{style: StyleOperator} from style_arrays' arrays (the styles a folder has, in STYLES' order)."""
    sigma = float(arrays["smoothing_cm"]) if "smoothing_cm" in arrays else 0.0
    smoothing = style_smoothing(arrays["mean"], sigma) if sigma > 0 else None
    return {name: StyleOperator(arrays["mean"], arrays[f"gain_{name}"], arrays[f"common_{name}"],
                                arrays.get("identity_modes"), smoothing)
            for name in STYLES if f"gain_{name}" in arrays}


# The per-person style is scaled back until strength 1 neither folds a triangle nor makes an edge
# longer than MAX_EDGE_RATIO × its length on the regular face, with this margin (strengths above 1
# stop before either: smoothing.apply_strength).
SAFETY = 0.95


def safe_caricature(operator: StyleOperator, neutral: np.ndarray, triangles: np.ndarray,
                    edges: np.ndarray) -> tuple[np.ndarray, float]:
    """(the person's styled neutral (n, 3) float32 cm, the share t in (0, 1] of the style kept):
    b + t (c(b) − b) with t as large as keeps strength 1 clean (no fold, no edge over 3×). Faces far
    out in the identity space have thin lip triangles that a doubled deviation folds (measured on
    wide generated identities: half fold before 1.1–1.3× the style)."""
    b = np.asarray(neutral, np.float32)
    full = operator(b)
    limit = min(fold_limit(b, full, triangles, start=0.0), edge_limit(b, full, edges, MAX_EDGE_RATIO))
    t = min(1.0, SAFETY * limit)
    return (b + t * (full - b)).astype(np.float32), float(t)


# expression_safe: each round halves the identity change at the failing elements' vertices and
# less so around them (a Gaussian of the distance to the nearest one), so the change stays smooth
# and the face keeps its style elsewhere. Measured on ICT's 240 held-out frames (classic): a cut
# that stops at a ring of the mesh folds the triangles there (unclean frame bases 33 -> 126);
# σ 0.8 cm left 6 but crumpled the neck below an open jaw's failing chin and left long_face at
# 41 -> 42; σ 1.6 cm, with the open jaw and mouth pairs among the probes: a smooth neck, 6 and 8.
GIVE_WAY = 0.5
GIVE_WAY_CM = 1.6
GIVE_WAY_ROUNDS = 8


def expression_safe(neutral: np.ndarray, styled: np.ndarray, probes: np.ndarray, triangles: np.ndarray,
                    edges: np.ndarray, strength: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(the styled neutral (n, 3) float32 cm whose identity change c = styled − neutral stays clean
    on every probe expression, (n,) bool the vertices where it gave way: within 3 GIVE_WAY_CM of
    them c is smaller, elsewhere it is untouched).

    A frame puts the session's identity change on the person's expression, x + s·c; where a probe
    expression p (p, n, 3) (expression_probes: a shut lid's squashed triangles, a wide mouth's
    corners) folds a triangle or over-stretches an edge of neutral + p under s·c, c gives way
    around those elements' vertices (GIVE_WAY), for up to GIVE_WAY_ROUNDS rounds. Done once per
    session and style: every frame then gets the same identity (a face whose caricature changed
    only on the frames that would fold reads as another person on those frames), and the
    per-frame back-off (Translator) is left for what no probe foresaw."""
    b = np.asarray(neutral, np.float64)
    change = np.asarray(styled, np.float64) - b
    triangles, edges = np.ascontiguousarray(triangles, np.int32), np.ascontiguousarray(edges, np.int32)
    cut = np.zeros(len(b), bool)
    for _ in range(GIVE_WAY_ROUNDS):
        failing = np.zeros(len(b), bool)
        for p in probes:
            x = b + p
            failing |= failing_vertices(x, x + change, strength, triangles, edges)
        if not failing.any():
            break
        cut |= failing
        distance, _ = cKDTree(b[failing]).query(b, distance_upper_bound=3.0 * GIVE_WAY_CM)
        level = np.exp(-np.minimum(distance, 1e6) ** 2 / (2.0 * GIVE_WAY_CM**2))
        change *= (1.0 - GIVE_WAY * level)[:, None]
    return (b + change).astype(np.float32), cut
