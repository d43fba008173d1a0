"""The whole head (issue 14) on the multiview fixture sets with the builtin pack: silhouette IoU per
view, closedness from 36 yaws x 3 pitches (weights 0 and jawOpen 1; regular and caricature at
strengths 0, 1, 2), eye rotation, head-texture fill and colours, GLB size and validation, and
the build time of 5 views. With --face-model ict the same figures for the ICT pack's own head
(facemodel.ict_head) into head_ict.json; its caricature only where ICT translation weights exist
(the JSON says when they do not), and no gaze run (the tracker does not depend on the pack).

    python -m bench.head [--sets facegeo_S3_man_phone facegeo_S1_lab] [--size 256] [--face-model ict]

Closed: rendered masks of all parts; a background pixel inside the head's outline is one inside
the outline's filled outer contour that the raster leaves uncovered ("worst_view"); "worst_view_exact"
counts those that no projected triangle covers in exact arithmetic either (the raster's cracks along
shared edges are not holes in the surface). Silhouette IoU: rendered head vs the
person-segmentation mask, both above the chin's cut (reconstruction.head_silhouette.head_mask).
Writes bench/results/head.json (head_ict.json for the ICT pack).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from bench.common import write_result  # noqa: E402
from magicmirror.settings import get_settings

MULTIVIEW = Path(__file__).resolve().parents[2] / "shared/fixtures/faces/multiview"
YAWS = np.arange(36) * 10.0
PITCHES = (-30.0, 0.0, 30.0)
STRENGTHS = (0.0, 1.0, 2.0)
MATCH_LAB = 10.0  # OpenCV 8-bit Lab units (L scaled to 0..255)
VIDEOS = MULTIVIEW.parent / "videos"
GAZE_VIDEOS = ("liveportrait/d3.mp4", "liveportrait/d18.mp4")


def holes_inside_outline(mask: np.ndarray) -> np.ndarray:
    """(h, w) bool: pixels inside the mask's filled outer contours that the mask does not cover."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros(mask.shape, np.uint8)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    return (filled > 0) & ~mask


def _side(u: np.ndarray, v: np.ndarray, p: np.ndarray) -> np.ndarray:
    return (v[:, 0] - u[:, 0]) * (p[1] - u[:, 1]) - (v[:, 1] - u[:, 1]) * (p[0] - u[:, 0])


def _uncovered(pixels: np.ndarray, corners: np.ndarray) -> int:
    """How many pixel centres (m, 2) no projected triangle (f, 3, 2) covers in exact float64
    arithmetic (edges included): the raster's one-pixel cracks along shared edges are not holes."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    count = 0
    for p in pixels:
        s1, s2, s3 = _side(a, b, p), _side(b, c, p), _side(c, a, p)
        inside = ((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))
        count += int(not inside.any())
    return count


def closedness(parts_vertices: list[np.ndarray], parts_triangles: list[np.ndarray], size: int,
               names: list[str]) -> dict:
    """Background pixels inside the outline over YAWS x PITCHES (worst view, total, and the parts
    drawn next to them)."""
    from magicmirror.texture.raster import rasterize
    from magicmirror.texture.render import orbit_camera

    vertices = np.concatenate(parts_vertices)
    offsets = np.cumsum([0] + [len(v) for v in parts_vertices[:-1]])
    triangles = np.concatenate([t + o for t, o in zip(parts_triangles, offsets, strict=True)])
    part_of = np.concatenate([np.full(len(t), i) for i, t in enumerate(parts_triangles)])
    worst, total, views, around, true_worst = 0, 0, 0, set(), 0
    for pitch in PITCHES:
        for yaw in YAWS:
            cam = orbit_camera(vertices, float(yaw), size, float(pitch))
            pix, z = cam.project(vertices)
            front = np.flatnonzero((z[triangles] > 1e-6).all(axis=1))
            raster = rasterize(pix, triangles[front], size, size, depth=z)
            holes = holes_inside_outline(raster.mask)
            near = cv2.dilate(holes.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
            around |= set(part_of[front[raster.triangle[near & raster.mask]]].tolist())
            uncovered = _uncovered(np.argwhere(holes)[:, ::-1] + 0.5, pix[triangles[front]])
            worst, total, views = max(worst, int(holes.sum())), total + int(holes.sum()), views + 1
            true_worst = max(true_worst, uncovered)
    return {"views": views, "background_pixels_inside_total": total, "worst_view": worst,
            "parts_around": [names[i] for i in sorted(around)], "worst_view_exact": true_worst}


def eye_rotation_deg(assets) -> float:
    """Angle (degrees, + = outward, towards +X) the left eye's gaze turns at eyeLookOut_L = 1."""
    eye = assets.head.part("eye_L")
    centre = assets.head.eye_centres[0]  # the centre of rotation (ICT's eyeball is a cap, not a sphere)
    front = int(np.argmax(eye.vertices[:, 2]))
    a = eye.vertices[front] - centre
    b = a + eye.targets["eyeLookOut_L"][front]
    angle = np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))
    return float(angle * np.sign(b[0] - a[0]))


def back_colours(assets, images, cameras) -> dict:
    """Head-texture fill, and the share of the back half's texels whose Lab colour lies within
    MATCH_LAB of a colour the photos saw on the head or face (the photos' colours at the seen head
    texels, before any fill, and the face texture): "within the range of the hair and skin the
    photos saw"."""
    from scipy.spatial import cKDTree

    from magicmirror.texture.head_fill import texel_points

    tex = assets.head_texture
    if assets.texels is not None:  # the pack's own head uv: every texel but the sockets' disc
        points, head_texels = assets.texels.points, ~assets.texels.cavity
    else:
        points, _, t = texel_points(assets.head.grid, tex.texture.shape[0])
        head_texels = t > 0
    lab = cv2.cvtColor(tex.texture, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(float)
    back = (points[..., 2] < assets.head.shape.centre[2]).ravel() & head_texels.ravel()
    face = cv2.cvtColor(assets.atlas[:, :assets.atlas.shape[0]], cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(float)
    photo = cv2.cvtColor(np.clip(tex.seen_rgb, 0, 255).astype(np.uint8)[None], cv2.COLOR_RGB2LAB)[0].astype(float)
    seen = np.concatenate([photo, face[::5]])
    distance, _ = cKDTree(seen).query(lab[back])
    return {"filled_fraction": tex.filled_fraction, "seen_fraction": round(float(tex.seen.mean()), 4),
            "back_half_within_seen_colours": round(float((distance <= MATCH_LAB).mean()), 4),
            "back_half_lab_distance_p95": round(float(np.percentile(distance, 95)), 2),
            "hair_rgb": [int(c) for c in tex.hair_rgb], "skin_rgb": [int(c) for c in tex.skin_rgb]}


def silhouette_ious(assets, cameras, masks) -> list[dict]:
    from magicmirror.avatar.head_assets import cut_points
    from magicmirror.reconstruction.head_silhouette import head_mask, iou, render_mask

    part = assets.head.part("head")
    used = set(assets.silhouettes.views_used) if assets.silhouettes else set()
    out = []
    for i, (cam, prob) in enumerate(zip(cameras, masks, strict=True)):
        if prob is None:
            out.append({"view": i, "iou": None, "used": False})
            continue
        target, region = head_mask(prob, cam, cut_points(assets.head))
        out.append({"view": i, "iou": round(iou(render_mask(part.vertices, part.triangles, cam) & region, target), 4),
                    "used": i in used})
    return out


def rig_closedness(assets, rig, size: int, weights_dir: Path | None) -> dict:
    """Closedness for the regular rig and the caricature at each strength (weights_dir: the pack's
    translation weights, None where there are none), weights 0 and jawOpen 1 (the parts' own
    jawOpen targets applied too: the ICT head's lower teeth turn with its jaw)."""
    from magicmirror.avatar.head_assets import posed_parts
    from magicmirror.translation.serving import Translator

    tris = [p.triangles for p in assets.head.parts]
    names = [p.name for p in assets.head.parts]
    jaw = rig.deltas[list(rig.names).index("jawOpen")]
    faces = {"regular": (rig.b0, rig.b0 + jaw)}
    if weights_dir is not None:
        translator = Translator.create(rig.face_model, weights_dir)
        translator.set_neutral(rig.b0)
        for s in STRENGTHS:
            faces[f"caricature_{s:g}"] = tuple(
                translator.translate_batch(np.stack([rig.b0, rig.b0 + jaw]).astype(np.float32), s)
            )
    out: dict[str, dict | str] = {}
    for name, (neutral, open_jaw) in faces.items():
        out[name] = {"weights_0": closedness(posed_parts(assets, neutral), tris, size, names),
                     "jawOpen_1": closedness(posed_parts(assets, open_jaw, {"jawOpen": 1.0}), tris, size, names)}
    if weights_dir is None:
        out["caricature"] = (f"absent: no {rig.face_model} translation weights on this machine "
                             f"(magicmirror train --face-model {rig.face_model}), so no caricature.glb")
    return out


def gaze_correlation(video: Path, max_frames: int = 150) -> dict:
    """Per frame of a fixture video: the tracked gaze (eyeLookOut_L - eyeLookIn_L from
    tracking.gaze) against the iris model's iris-centre offset of the left eye; Pearson r."""
    from magicmirror.media.video import iter_frames
    from magicmirror.perception import VideoFaceTracker, create_landmarker
    from magicmirror.tracking.gaze import gaze_weights

    tracker = VideoFaceTracker(create_landmarker(get_settings().model_dir, threads=1), eyes_per_frame=2)
    gaze, offsets = [], []
    for index, _, rgb in iter_frames(video):
        if index >= max_frames:
            break
        faces = tracker.process(rgb)
        if faces and faces[0].iris_offsets and "L" in faces[0].iris_offsets:
            w = gaze_weights(faces[0].iris_offsets)
            gaze.append(w["eyeLookOut_L"] - w["eyeLookIn_L"])
            offsets.append(float(faces[0].iris_offsets["L"][0]))
    r = float(np.corrcoef(gaze, offsets)[0, 1]) if len(gaze) > 2 and np.std(gaze) > 0 else None
    return {"video": video.name, "frames": len(gaze), "pearson_r": None if r is None else round(r, 4),
            "offset_range": [round(min(offsets), 4), round(max(offsets), 4)] if offsets else None}


def _weights_dir(face_model: str) -> Path | None:
    from magicmirror.translation import weights_dir_for

    path = weights_dir_for(face_model, get_settings().cache_dir)
    return path if (path / "meta.json").is_file() else None


def one_set(name: str, size: int, face_model: str = "builtin") -> dict:
    from magicmirror.avatar import BuildOptions, build_avatar
    from magicmirror.avatar.build import detect_landmarks, person_masks
    from magicmirror.avatar.head_assets import build_head_assets, build_ict_head_assets
    from magicmirror.facemodel.blendshapes import BlendshapeModel
    from magicmirror.facemodel.library import load_face_model, load_ict_head
    from magicmirror.formats.gltf_validation import validate_gltf, validator_available
    from magicmirror.media.images import read_image
    from magicmirror.perception import create_landmarker
    from magicmirror.reconstruction.static_modeling import reconstruct
    from magicmirror.texture import build_texture

    photos = sorted(p for p in (MULTIVIEW / name).iterdir() if p.suffix.lower() in (".png", ".jpg"))[:5]
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), time.process_time()
        doc = build_avatar(
            photos, Path(tmp) / "avatar", get_settings().installation(), BuildOptions(face_model=face_model)
        )
        build_s, build_cpu_s = time.perf_counter() - t0, time.process_time() - c0
        glbs = {f: (Path(tmp) / "avatar" / f) for f in ("regular.glb", "caricature.glb")}
        sizes = {f: round(p.stat().st_size / 1e6, 3) for f, p in glbs.items() if p.exists()}
        errors = ({f: validate_gltf(p)["issues"]["numErrors"] for f, p in glbs.items() if p.exists()}
                  if validator_available() else None)
    images = [read_image(p) for p in photos]
    model = load_face_model(face_model, get_settings().ict_files())
    landmarks, _ = detect_landmarks(images, [p.name for p in photos], create_landmarker(get_settings().model_dir))
    result = reconstruct(images, landmarks, [p.name for p in photos], model)
    texture = build_texture(images, result.cameras, result.b0, model.triangles, model.uv, model.triangle_uv,
                            style="comic")
    masks = person_masks(images, [], get_settings().model_dir)
    if face_model == "ict":
        source = load_ict_head(get_settings().ict_files())
        assets = build_ict_head_assets(images, result.cameras, result.b0, model, source, texture,
                                       model.landmark_vertices(result.b0), masks)
    else:
        assets = build_head_assets(images, result.cameras, result.b0, model.triangles, texture, None, masks)
    rig = BlendshapeModel(result.b0, result.deltas, result.names, model.triangles, model.landmark_triangles,
                          model.landmark_barycentric, result.albedo, model.name)
    ious = silhouette_ious(assets, result.cameras, masks)
    values = [v["iou"] for v in ious if v["iou"] is not None]
    return {"photos": [p.name for p in photos], "image_size": list(images[0].shape[1::-1]),
            "build_total_s": round(build_s, 2), "build_timings_s": doc["timings_s"],
            "build_total_cpu_s": round(build_cpu_s, 2), "build_timings_cpu_s": doc["timings_cpu_s"],
            "silhouette": {"per_view": ious, "median": round(float(np.median(values)), 4) if values else None,
                           "worst": round(float(np.min(values)), 4) if values else None,
                           "views_used": doc["head"]["silhouette_views"],
                           "rejected": doc["head"]["silhouette_rejected"]},
            "closed": rig_closedness(assets, rig, size, _weights_dir(face_model)),
            "eye_look_out_L_deg": round(eye_rotation_deg(assets), 2),
            "texture": back_colours(assets, images, result.cameras),
            "glb_mb": sizes, "validator_errors": errors}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sets", nargs="+", default=["facegeo_S3_man_phone", "facegeo_S1_lab"])
    parser.add_argument("--size", type=int, default=256, help="closedness render size (pixels)")
    parser.add_argument("--face-model", choices=("builtin", "ict"), default="builtin")
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    load = os.getloadavg()
    if args.face_model == "ict" and not get_settings().ict_files().present():
        print("no ICT-FaceKit pack (MM_ICT_PATH): nothing measured")
        return 0
    results = {name: one_set(name, args.size, args.face_model) for name in args.sets if (MULTIVIEW / name).is_dir()}
    if not results:
        print("no multiview fixtures (../shared/fixtures/faces/multiview): nothing measured")
        return 0
    gaze = [gaze_correlation(VIDEOS / v) for v in GAZE_VIDEOS if (VIDEOS / v).is_file()] \
        if args.face_model == "builtin" else "not run: the tracker's gaze does not depend on the face model (head.json)"
    path = write_result("head" if args.face_model == "builtin" else f"head_{args.face_model}",
                        {"face_model": args.face_model, "load_average": [round(x, 2) for x in load],
                         "closed_render_px": args.size, "sets": results, "gaze": gaze})
    print(f"gaze: {gaze}")
    for name, r in results.items():
        closed = {k: max(v["weights_0"]["worst_view"], v["jawOpen_1"]["worst_view"]) for k, v in r["closed"].items()
                  if isinstance(v, dict)}
        print(
            f"{name}: IoU median {r['silhouette']['median']} worst {r['silhouette']['worst']}; "
            f"closed worst bg px {closed}; eyeLookOut_L {r['eye_look_out_L_deg']} deg; "
            f"texture {r['texture']}; build {r['build_total_s']} s; GLB {r['glb_mb']} MB, "
            f"errors {r['validator_errors']}"
        )
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
