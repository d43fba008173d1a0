"""Build an avatar folder from photos: landmarks -> static modeling -> texture -> files.

Orchestration only (files, model loading, progress); the science is magicmirror.reconstruction and
magicmirror.texture. Progress is reported as progress(stage, fraction in [0, 1]) with stages
landmarks, coarse_fit, lighting, refinement, blendshapes, texture, caricature, write.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magicmirror.avatar.folder import (
    AVATAR_JSON,
    AVATAR_SCHEMA_VERSION,
    BLENDSHAPES,
    REGULAR_GLB,
    REGULAR_OBJ,
    atomic_folder,
    write_json,
)
from magicmirror.errors import InputError
from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.facemodel.blendshapes import BlendshapeModel, save_blendshapes
from magicmirror.facemodel.library import IctFiles
from magicmirror.facemodel.pack import FaceModel
from magicmirror.formats.glb import FaceMesh, write_glb
from magicmirror.formats.obj import write_obj
from magicmirror.reconstruction.input_checks import check_photo_count, check_sizes
from magicmirror.reconstruction.static_modeling import StaticParams, StaticResult, reconstruct

Progress = Callable[[str, float], None]
TEXTURE_PNG = "texture.png"
# Photos longer than this on a side are decoded scaled down: the largest texture is 4096 texels
# across the whole head, which a 4096-pixel photo already over-samples.
MAX_PHOTO_SIDE = 4096


@dataclass(frozen=True)
class BuildOptions:
    """face_model: "builtin" | "ict" | a pack path, None for the default (ict when present);
    style: a --style value ("none": the photos fused unstylized); seed; texture_size in texels;
    shape_style: the caricature.glb's shape style (magicmirror.translation.styles; None: classic)."""

    face_model: str | None = None
    style: str = "cel"
    seed: int = 0
    texture_size: int = 1024
    shape_style: str | None = None


@dataclass(frozen=True)
class Installation:
    """What the installation gives a build (the caller reads it from settings:
    magicmirror.settings.Settings.installation()): model_dir, the perception model files;
    cache_dir, built packs and trained translator weights; ict, the ICT-FaceKit files (None:
    builtin only); max_photo_pixels, a photo's decode limit; lambda_reg, static modeling's Eq. 2
    λ_reg (per working px²)."""

    model_dir: Path
    cache_dir: Path
    ict: IctFiles | None
    max_photo_pixels: int
    lambda_reg: float


class StageClock:
    """Wall (perf_counter) and CPU (process_time: this process's threads, not the machine's other
    work) seconds per build stage, and both totals since the clock was made."""

    def __init__(self) -> None:
        self.wall: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self._start = (time.perf_counter(), time.process_time())

    @contextmanager
    def stage(self, name: str, wall: bool = True) -> Iterator[None]:
        w0, c0 = time.perf_counter(), time.process_time()
        yield
        if wall:
            self.wall[name] = time.perf_counter() - w0
        self.cpu[name] = time.process_time() - c0

    def finish(self) -> None:
        self.wall["total"] = time.perf_counter() - self._start[0]
        self.cpu["total"] = time.process_time() - self._start[1]


def _photo_name(path: Path) -> str:
    return Path(path).name


def detect_landmarks(images: list[np.ndarray], names: list[str], landmarker) -> tuple[list[np.ndarray], list[str]]:
    """(468, 3) landmarks of the largest face per photo (perception.create_landmarker's landmarker);
    InputError naming a photo without a face."""
    out, warnings = [], []
    for image, name in zip(images, names, strict=True):
        faces = landmarker.detect(image)
        if not faces:
            raise InputError(f"{name}: no face found (use a well-lit photo showing the whole face)")
        if len(faces) > 1:
            warnings.append(f"{name}: {len(faces)} faces found; using the largest")
        out.append(np.asarray(faces[0].landmarks, np.float64))
    return out, warnings


def _texture_stage(images, result: StaticResult, model: FaceModel, options: BuildOptions, report: Progress,
                   masks: list):
    """The fused texture map (paper 4.2-4.3); style "none" fuses the photos unstylized. masks: each
    photo's person probability or None (person_masks); a view without one trusts every pixel."""
    from magicmirror.texture import build_texture
    from magicmirror.texture.face_region import FACE_OVAL, frontal_face_triangles

    landmarks = model.landmark_vertices(result.b0)
    if all(m is None for m in masks):
        masks = None
    else:
        masks = [np.ones(im.shape[:2], np.float32) if m is None else m for im, m in zip(images, masks, strict=True)]
    texture = build_texture(images, result.cameras, result.b0, model.triangles, model.uv, model.triangle_uv,
                            style=options.style, seed=options.seed, size=options.texture_size,
                            progress=lambda f: report("texture", f),
                            face_triangles=frontal_face_triangles(result.b0, model.triangles,
                                                                  landmarks[list(FACE_OVAL)]),
                            person_masks=masks, landmarks=landmarks)
    return texture


def _head_stage(images, result: StaticResult, model: FaceModel, texture, masks: list, warnings: list[str],
                ict: IctFiles | None = None):
    """The whole head around b0: the ICT pack's own (facemodel.ict_head) when the model is ICT and
    its source is installed, else the generated one (facemodel.head); None for a face mesh it
    cannot grow from."""
    from magicmirror.avatar.head_assets import build_head_assets, build_ict_head_assets, has_face_holes
    from magicmirror.facemodel.library import ICT, load_ict_head

    if model.name == ICT and ict is not None:
        try:
            source = load_ict_head(ict)
        except InputError as exc:
            warnings.append(f"ICT head unavailable ({exc}); the head is the generated one")
        else:
            return build_ict_head_assets(images, result.cameras, result.b0, model, source, texture,
                                         model.landmark_vertices(result.b0), masks)

    if not has_face_holes(result.b0, model.triangles):
        warnings.append(f"face model {model.name}: no generated head for this topology; the avatar is the face only")
        return None
    return build_head_assets(images, result.cameras, result.b0, model.triangles, texture,
                             model.landmark_vertices(result.b0), masks)


def person_masks(images, warnings: list[str], model_dir: Path) -> list:
    """Each photo's (h, w) float32 person probability (perception.segmentation), None where it
    fails; all None (with a warning) when the segmentation model is not installed: the head stays
    the template and the texture trusts every pixel, background included."""
    from magicmirror.perception import create_segmenter

    try:
        segmenter = create_segmenter(model_dir, threads=1)
    except Exception as exc:  # noqa: BLE001 - a missing or broken model file must not fail the build
        warnings.append(f"person segmentation unavailable ({exc}); the head is the template and "
                        "the background may reach the texture")
        return [None] * len(images)
    out = []
    for image in images:
        try:
            out.append(segmenter(image))
        except Exception:  # noqa: BLE001 - one failed view only loses its silhouette
            out.append(None)
    return out


def _head_writer(out_dir: Path, head, names):
    """caricature_avatar's write_rig for the whole head: caricature.glb and caricature_*.png."""
    if head is None:
        return None
    from magicmirror.avatar.head_assets import CARICATURE_YAWS, write_head_outputs

    def write(path: Path, b0: np.ndarray, deltas: np.ndarray) -> None:
        write_head_outputs(Path(path).parent, head, b0, deltas, tuple(names), Path(path).name, "caricature",
                           CARICATURE_YAWS)
    return write


def _caricature_step(out_dir: Path, blendshapes: BlendshapeModel, texture, report: Progress,
                     cache_dir: Path, head=None, shape_style: str | None = None) -> None:
    """DIR/caricature.glb (translation.caricature_avatar) with texture the TextureResult or None."""
    from magicmirror.translation import caricature_avatar, weights_dir_for

    caricature_avatar(out_dir=out_dir, blendshapes=blendshapes, texture=texture,
                      progress=lambda f: report("caricature", f),
                      weights_dir=weights_dir_for(blendshapes.face_model, cache_dir),
                      write_rig=_head_writer(out_dir, head, blendshapes.names), shape_style=shape_style)


def write_vrms(folder: Path, label: str) -> list[Path]:
    """regular.vrm and caricature.vrm (VRM 1.0, formats.vrm) beside the rig GLBs the folder has."""
    from magicmirror.formats.vrm import VrmMeta, vrm_from_glb

    written = []
    for kind in ("regular", "caricature"):
        glb = folder / f"{kind}.glb"
        if glb.is_file():
            path = folder / f"{kind}.vrm"
            path.write_bytes(vrm_from_glb(glb.read_bytes(), VrmMeta(f"{label} ({kind})")))
            written.append(path)
    return written


def _write_meshes(tmp: Path, result: StaticResult, model: FaceModel, texture, head=None) -> None:
    triangles = model.triangles
    if texture is None:
        write_glb(tmp / REGULAR_GLB, FaceMesh(result.b0, triangles, result.deltas, result.names))
        write_obj(tmp / REGULAR_OBJ, result.b0, triangles, model.uv, model.triangle_uv)
    elif head is None:
        from magicmirror.texture import write_texture_assets

        # texture.png, labels.png, renders and the textured regular.glb
        write_texture_assets(tmp, texture, result.b0, triangles, result.deltas, result.names)
    else:
        from magicmirror.texture.assets import write_texture_files

        write_texture_files(tmp, texture)  # the whole head's GLB and renders are written below
    if texture is not None:
        write_obj(tmp / REGULAR_OBJ, result.b0, triangles, texture.uv, texture.triangle_uv, texture_file=TEXTURE_PNG)
    if head is not None:
        from magicmirror.avatar.head_assets import write_head_outputs
        from magicmirror.texture.head_render import HEAD_RENDER_YAWS

        write_head_outputs(tmp, head, result.b0, result.deltas, tuple(result.names), REGULAR_GLB, "render",
                           HEAD_RENDER_YAWS)


def summary_json(result: StaticResult, model: FaceModel, names: list[str], timings: dict, warnings: list[str],
                 texture, head=None) -> dict:
    """The avatar.json document."""
    views = []
    for name, v, cam in zip(names, result.views, result.cameras, strict=True):
        views.append({"photo": name, "width": cam.width, "height": cam.height,
                      "yaw_deg": round(v.yaw, 2), "pitch_deg": round(v.pitch, 2), "roll_deg": round(v.roll, 2),
                      "visible_vertices": v.visible_vertices,
                      "visible_fraction": round(v.visible_vertices / model.n_vertices, 4),
                      "reprojection_error_iod_before": round(v.error_before, 5),
                      "reprojection_error_iod_after": round(v.error_after, 5),
                      "focal_length_px": round(float(cam.K[0, 0]), 3), "camera": cam.to_dict()})
    return {
        "schema_version": AVATAR_SCHEMA_VERSION, "face_model": model.name, "n_vertices": model.n_vertices,
        "n_triangles": int(len(model.triangles)), "n_blendshapes": len(APPLE_NAMES),
        "blendshape_names": list(APPLE_NAMES), "n_views": len(names),
        "focal_factor": round(result.focal_factor, 5),
        "focal_length_px": round(float(result.cameras[0].K[0, 0]), 3),
        "refined": result.refined, "n_correspondences": result.n_correspondences,
        "reprojection_error_iod": round(result.reprojection_error_iod_after, 5),
        "reprojection_error_iod_before": round(result.reprojection_error_iod_before, 5),
        "reprojection_error_iod_after": round(result.reprojection_error_iod_after, 5),
        "photo_consistency_before": round(result.photo_consistency_before, 5),
        "photo_consistency_after": round(result.photo_consistency_after, 5),
        "lighting_residual": round(result.lighting_residual, 5),
        "views": views, "texture": texture.summary() if texture is not None else None,
        "head": head.summary() if head is not None else None,
        "timings_s": {k: round(v, 3) for k, v in timings.items()}, "warnings": warnings,
    }


def build_avatar(photos: list[Path], out_dir: Path, installation: Installation, options: BuildOptions | None = None,
                 progress: Progress | None = None, landmarker=None) -> dict:
    """Photos of one person -> the avatar folder out_dir (written atomically); returns avatar.json's dict.
    landmarker: a perception landmarker to reuse (default: one from installation.model_dir).

    InputError (naming the photo) for unusable input; nothing is written then."""
    from magicmirror.facemodel.library import default_face_model_name, load_face_model
    from magicmirror.media.images import read_image

    options = options or BuildOptions()
    if options.shape_style is not None:
        from magicmirror.translation.styles import get_style

        get_style(options.shape_style)  # an unknown name fails before the photos are read
    report = progress or (lambda stage, fraction: None)
    clock = StageClock()
    photos = [Path(p) for p in photos]
    names = [_photo_name(p) for p in photos]
    with clock.stage("read"):
        check_photo_count(names)
        images = [read_image(p, installation.max_photo_pixels, max_side=MAX_PHOTO_SIDE) for p in photos]
        warnings = check_sizes([(im.shape[1], im.shape[0]) for im in images], names)
        model = load_face_model(options.face_model or default_face_model_name(installation.ict), installation.ict)

    report("landmarks", 0.0)
    with clock.stage("landmarks"):
        if landmarker is None:
            from magicmirror.perception import create_landmarker

            landmarker = create_landmarker(installation.model_dir, threads=1)
        landmarks, lm_warnings = detect_landmarks(images, names, landmarker)
    warnings += lm_warnings
    report("landmarks", 1.0)

    with clock.stage("static_modeling", wall=False):  # its own stages' wall times come with the result
        result = reconstruct(images, landmarks, names, model, StaticParams(lambda_reg=installation.lambda_reg),
                             report)
    clock.wall.update(result.timings)
    warnings += result.warnings

    with clock.stage("texture"):
        masks = person_masks(images, warnings, installation.model_dir)
        texture = _texture_stage(images, result, model, options, report, masks)
    with clock.stage("head"):
        head = _head_stage(images, result, model, texture, masks, warnings, installation.ict)

    report("write", 0.0)
    blendshapes = BlendshapeModel(result.b0, result.deltas, result.names, model.triangles,
                                  model.landmark_triangles, model.landmark_barycentric, result.albedo, model.name)
    with atomic_folder(out_dir) as tmp:
        with clock.stage("write"):
            _write_meshes(tmp, result, model, texture, head)
            save_blendshapes(blendshapes, tmp / BLENDSHAPES)
        with clock.stage("caricature"):
            _caricature_step(tmp, blendshapes, texture, report, installation.cache_dir, head, options.shape_style)
            write_vrms(tmp, "Magic Mirror avatar")
        clock.finish()
        doc = summary_json(result, model, names, clock.wall, warnings, texture, head)
        doc["timings_cpu_s"] = {k: round(v, 3) for k, v in clock.cpu.items()}
        if head is not None:
            doc["head"] = head.summary(names)
        doc["shape_style"] = options.shape_style
        write_json(tmp / AVATAR_JSON, doc)
    report("write", 1.0)
    return doc
