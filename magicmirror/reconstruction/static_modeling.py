"""Static modeling (paper 4.1): photos + their landmarks -> personalized neutral b0 and blendshapes.

Steps and progress stages: coarse_fit (identity, poses, focal), lighting (Eq. 1), displacement (Eq. 2),
bundle_adjustment (Eq. 3), laplacian (deformation onto the points), blendshapes (deformation transfer).
Pure: arrays in, arrays out; the avatar package does the files.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np
import scipy.sparse as sp

from magicmirror.facemodel.pack import FaceModel
from magicmirror.frames import head_euler_degrees
from magicmirror.reconstruction.bundle_adjustment import Observations, bundle_adjust
from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.reconstruction.coarse_fit import (
    CoarseFit,
    fit_coarse,
    reprojection_error_iod,
)
from magicmirror.reconstruction.deformation_transfer import transfer_expressions
from magicmirror.reconstruction.displacement import (
    photo_consistency,
    prepare_view,
    sample_bilinear,
    solve_displacements,
)
from magicmirror.reconstruction.input_checks import check_parallax, check_same_person, skin_chroma
from magicmirror.reconstruction.landmark_sets import landmark_weights
from magicmirror.reconstruction.laplacian_deformation import deform_to_points
from magicmirror.reconstruction.lighting import Lighting, fit_lighting
from magicmirror.reconstruction.mesh_ops import barycentric_matrix, vertex_normals
from magicmirror.reconstruction.visibility import visible_vertices

Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class StaticParams:
    """n_identity: identity modes fitted; lambda_reg: Eq. 2's λ_reg (per working px², against the mean
    squared normalized patch residual); refine_vertices: most vertices refined by Eq. 2 (a subsample);
    working_iod_px: inter-ocular distance the photos are resized to for Eq. 2; coarse_blur: blur (working
    px) of the first Gauss-Newton level, 0 for one level; min_parallax_deg: below
    this spread of view directions the refinement is skipped; landmark_sigma: landmark noise / IOD;
    identity_max_chroma: a photo whose face colour departs this far (CIELAB a*b*) from the others' is
    another person (input_checks.check_same_person)."""

    n_identity: int = 40
    lambda_reg: float = 0.02
    refine_vertices: int = 1500
    working_iod_px: float = 90.0
    min_parallax_deg: float = 8.0
    landmark_sigma: float = 0.02
    patch: int = 7
    coarse_blur: float = 2.5
    seed: int = 0
    identity_max_chroma: float = 12.0


@dataclass(frozen=True)
class ViewReport:
    """Per photo: yaw/pitch/roll (degrees, head relative to a frontal view), visible vertex count,
    landmark reprojection error / IOD before and after refinement."""

    yaw: float
    pitch: float
    roll: float
    visible_vertices: int
    error_before: float
    error_after: float


@dataclass
class StaticResult:
    """b0 (n, 3) float32 cm; deltas (k, n, 3) float32; names; albedo (n,) float32; cameras (refined) and
    coarse_cameras per view; focal_factor f / longer side; views; refined: whether Eqs. 2–3 ran;
    reprojection_error_iod_before/after: mean over views; photo_consistency_before/after: mean patch
    ZNCC across views of the refined vertices (displacement.photo_consistency) with the coarse mesh
    and cameras / with b0 and the adjusted cameras; timings (stage -> s); warnings."""

    b0: np.ndarray
    deltas: np.ndarray
    names: tuple[str, ...]
    albedo: np.ndarray
    cameras: list[ViewCamera]
    coarse_cameras: list[ViewCamera]
    focal_factor: float
    views: list[ViewReport]
    refined: bool
    reprojection_error_iod_before: float
    reprojection_error_iod_after: float
    lighting_residual: float
    n_correspondences: int = 0
    photo_consistency_before: float = float("nan")
    photo_consistency_after: float = float("nan")
    timings: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def _grey_at(rgb: np.ndarray, uv: np.ndarray) -> np.ndarray:
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    return sample_bilinear(grey, uv, cv2.BORDER_REPLICATE)


def fit_albedo(images: list[np.ndarray], cameras: list[ViewCamera], vertices: np.ndarray,
               normals: np.ndarray, visible: np.ndarray) -> Lighting:
    """Eq. 1 on the fitted mesh: per-view SH lighting and shared grey albedo from vertex colours."""
    intensity = np.stack([_grey_at(img, cam.project(vertices)[0]) for img, cam in zip(images, cameras, strict=True)])
    normals_cam = np.stack([normals @ cam.R.T for cam in cameras])
    return fit_lighting(intensity.astype(np.float64), visible, normals_cam)


def _refine(images, landmarks, model: FaceModel, coarse: CoarseFit, normals, visible, p: StaticParams,
            report: Progress):
    """Eqs. 2–3 and the Laplacian deformation -> (b0, cameras, focal_factor, n_correspondences, timings)."""
    timings = {}
    t0 = time.perf_counter()
    v = coarse.vertices
    multi = np.flatnonzero(visible.sum(axis=0) >= 2)
    rng = np.random.default_rng(p.seed)
    sample = np.sort(rng.choice(multi, min(p.refine_vertices, len(multi)), replace=False))
    scales = np.minimum(1.0, p.working_iod_px / coarse.iod_px)
    views = [prepare_view(img, s, blur=1.0) for img, s in zip(images, scales, strict=True)]
    coarse_views = [prepare_view(img, s, blur=p.coarse_blur) for img, s in zip(images, scales, strict=True)] \
        if p.coarse_blur > 0 else None
    disp = solve_displacements(views, coarse.cameras, v[sample], normals[sample], visible[:, sample],
                               p.lambda_reg, patch=p.patch, iod_px=coarse.iod_px, coarse_views=coarse_views)
    timings["displacement"] = time.perf_counter() - t0
    report("refinement", 0.3)

    t0 = time.perf_counter()
    # Keep points with a correspondence in at least two views; index them 0..m-1, landmarks after.
    counts = np.bincount(disp.vertex, minlength=len(sample))
    keep = counts >= 2
    new_index = np.cumsum(keep) - 1
    rows = keep[disp.vertex]
    m = int(keep.sum())
    nv = len(images)
    lm_w = landmark_weights() * (0.01 / p.landmark_sigma) ** 2
    obs = Observations(
        point=np.concatenate([new_index[disp.vertex[rows]], np.tile(m + np.arange(468), nv)]),
        view=np.concatenate([disp.view[rows], np.repeat(np.arange(nv), 468)]),
        uv=np.concatenate([disp.uv[rows], np.concatenate([np.asarray(x)[:, :2] for x in landmarks])]),
        weight=np.concatenate([np.clip(disp.ncc[rows], 0, 1), np.tile(lm_w, nv)]),
    )
    points0 = np.concatenate([v[sample[keep]], coarse.landmarks3d])
    ba = bundle_adjust(points0, coarse.cameras, coarse.focal_factor, obs, coarse.iod_px)
    timings["bundle_adjustment"] = time.perf_counter() - t0
    report("refinement", 0.8)

    t0 = time.perf_counter()
    n = len(v)
    C_vert = sp.csr_matrix((np.ones(m), (np.arange(m), sample[keep])), shape=(m, n))
    C_lm = barycentric_matrix(model.triangles, model.landmark_triangles, model.landmark_barycentric, n)
    C = sp.vstack([C_vert, C_lm]).tocsr()
    weights = np.concatenate([np.ones(m), landmark_weights()])
    b0 = deform_to_points(v, model.triangles, C, ba.points, weights)
    timings["laplacian"] = time.perf_counter() - t0
    consistency = (photo_consistency(views, coarse.cameras, v[sample], normals[sample], visible[:, sample], p.patch),
                   photo_consistency(views, ba.cameras, b0[sample], vertex_normals(b0, model.triangles)[sample],
                                     visible[:, sample], p.patch))
    return b0, ba.cameras, ba.focal_factor, int(rows.sum()), consistency, timings


def reconstruct(images: list[np.ndarray], landmarks: list[np.ndarray], names: list[str], model: FaceModel,
                params: StaticParams | None = None, progress: Progress | None = None) -> StaticResult:
    """images: (h, w, 3) uint8 RGB per view; landmarks: (468, 3) image px per view; names: the photos'
    names for messages. Raises InputError when the photos are not one person. -> StaticResult."""
    p = params or StaticParams()
    report = progress or (lambda stage, fraction: None)
    timings: dict[str, float] = {}
    warnings: list[str] = []
    sizes = [(img.shape[1], img.shape[0]) for img in images]

    report("coarse_fit", 0.0)
    t0 = time.perf_counter()
    coarse = fit_coarse(model, landmarks, sizes, n_identity=p.n_identity, sigma=p.landmark_sigma)
    timings["coarse_fit"] = time.perf_counter() - t0
    report("coarse_fit", 1.0)

    report("lighting", 0.0)
    t0 = time.perf_counter()
    normals = vertex_normals(coarse.vertices, model.triangles)
    visible = np.stack([visible_vertices(coarse.vertices, normals, model.triangles, c) for c in coarse.cameras])
    frontal = np.stack([visible_vertices(coarse.vertices, normals, model.triangles, c, min_cos=0.5)
                        for c in coarse.cameras])
    check_same_person(skin_chroma(images, coarse.cameras, coarse.vertices, frontal), names, p.identity_max_chroma)
    lighting = fit_albedo(images, coarse.cameras, coarse.vertices, normals, visible)
    timings["lighting"] = time.perf_counter() - t0
    report("lighting", 1.0)

    parallax_warning = check_parallax(coarse.cameras, names, p.min_parallax_deg)
    b0, cameras, focal = coarse.vertices, coarse.cameras, coarse.focal_factor
    n_corr, consistency = 0, (float("nan"), float("nan"))
    if parallax_warning:
        warnings.append(parallax_warning)
    else:
        report("refinement", 0.0)
        b0, cameras, focal, n_corr, consistency, t_ref = _refine(images, landmarks, model, coarse, normals,
                                                                 visible, p, report)
        timings.update(t_ref)
        report("refinement", 1.0)

    before = coarse.view_error
    after = reprojection_error_iod(model.landmark_vertices(b0), cameras, landmarks)
    refined = not parallax_warning
    if refined and after.mean() >= before.mean():
        warnings.append(f"refinement did not lower the landmark error ({after.mean():.4f} ≥ "
                        f"{before.mean():.4f} IOD); kept the coarse fit")
        b0, cameras, focal, after, refined = coarse.vertices, coarse.cameras, coarse.focal_factor, before, False

    report("blendshapes", 0.0)
    t0 = time.perf_counter()
    deltas = transfer_expressions(model.neutral, model.expression_modes, b0, model.triangles)
    timings["blendshapes"] = time.perf_counter() - t0
    report("blendshapes", 1.0)

    views = [ViewReport(*head_euler_degrees(c.R), int(visible[j].sum()), float(before[j]), float(after[j]))
             for j, c in enumerate(coarse.cameras)]
    return StaticResult(
        b0=b0.astype(np.float32), deltas=deltas, names=tuple(model.expression_names), albedo=lighting.albedo,
        cameras=cameras, coarse_cameras=coarse.cameras, focal_factor=focal, views=views, refined=refined,
        reprojection_error_iod_before=float(before.mean()), reprojection_error_iod_after=float(after.mean()),
        lighting_residual=lighting.residual, n_correspondences=n_corr,
        photo_consistency_before=consistency[0], photo_consistency_after=consistency[1] if refined else consistency[0],
        timings=timings, warnings=warnings)
