"""How artists exaggerate, measured on 2D caricatures (issue 16): per-region facts for the styles.

`python -m bench.caricature_statistics` runs the project's landmarker on every image under
../shared/fixtures/faces/caricatures (the drawn, painted and GAN-made caricatures and cartoons) and
on regular photos (the stylecarigan_pairs photos and the multiview fixture photos). Each face's 468
landmarks (x, y) are similarity-aligned (Procrustes) to the builtin pack's mean face seen from the
front, then measured: a few lengths per region (nose, chin, jaw, forehead, cheeks, eyes, mouth,
brows) as ratios to the mean face's length. Per measure it records, over caricatures and photos:
- common: the mean log-ratio of caricatures minus that of photos (what artists change on everyone);
- spread: the std of the caricatures' log-ratios over the photos' (how much more faces differ);
- pairs: over the photo -> caricature pairs of one person, the caricature's log-ratio deviation from
  the photos' mean along the photo's own (a slope through the origin: the exaggeration of this
  person's own deviation).
Writes magicmirror/data/caricature/artist_statistics.json (numbers only: no image, landmark set or
mesh from those files) and bench/results/caricature_statistics.json. Skips without ../shared.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np

from bench.common import write_result
from magicmirror.facemodel import load_builtin
from magicmirror.settings import get_settings

SHARED = Path(os.environ.get("MM_SHARED", Path(__file__).resolve().parents[2] / "shared"))
CARICATURES = SHARED / "fixtures" / "faces" / "caricatures"
MULTIVIEW = SHARED / "fixtures" / "faces" / "multiview"
FACTS = Path(__file__).resolve().parents[1] / "magicmirror" / "data" / "caricature" / "artist_statistics.json"
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")

# Lengths per region: (name, region, axis it mostly runs along, landmark pairs), MediaPipe indices; pairs are
# averaged (left and right). Left/right as the subject sees it.
MEASURES: tuple[tuple[str, str, str, tuple[tuple[int, int], ...]], ...] = (
    ("nose_length", "nose", "y", ((168, 2),)),
    ("nose_width", "nose", "x", ((98, 327),)),
    ("chin_length", "chin", "y", ((17, 152),)),
    ("jaw_width", "jaw", "x", ((172, 397),)),
    ("forehead_height", "forehead", "y", ((9, 10),)),
    ("face_width", "cheeks", "x", ((234, 454),)),
    ("eye_width", "eyes", "x", ((33, 133), (362, 263))),
    ("eye_height", "eyes", "y", ((159, 145), (386, 374))),
    ("eye_spacing", "eyes", "x", ((133, 362),)),
    ("mouth_width", "mouth", "x", ((61, 291),)),
    ("lip_height", "mouth", "y", ((0, 17),)),
    ("brow_to_eye", "brows", "y", ((159, 105), (386, 334))),
    ("face_height", "face", "y", ((10, 152),)),
)


def procrustes_2d(points: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(m, 2) points similarity-aligned (rotation, scale, translation) to target (m, 2)."""
    p, t = points - points.mean(0), target - target.mean(0)
    u, s, vt = np.linalg.svd(p.T @ t)
    r = u @ vt
    if np.linalg.det(r) < 0:
        u[:, -1] *= -1
        s[-1] *= -1
        r = u @ vt
    scale = s.sum() / (p**2).sum()
    return scale * p @ r + target.mean(0)


def measure(points: np.ndarray) -> np.ndarray:
    """(468, 2) aligned landmarks -> (len(MEASURES),) lengths in the mean face's units."""
    return np.array([np.mean([np.linalg.norm(points[a] - points[b]) for a, b in pairs])
                     for _, _, _, pairs in MEASURES])


def frontal_mean_landmarks() -> np.ndarray:
    """(468, 2) the builtin mean face's landmarks seen from the front, image axes (y down), cm."""
    model = load_builtin()
    lm = model.landmark_vertices(model.neutral.astype(np.float64))
    return np.c_[lm[:, 0], -lm[:, 1]]


# A face counts as frontal when its nose tip is off the cheeks' midpoint by under this share of the
# face's width (about 15 degrees of yaw): 2D lengths of turned faces measure the pose, not the face.
FRONTAL_OFFSET = 0.13
# The drawn or GAN-made caricatures proper; the other folders hold stylized cartoons (anime, Pixar,
# Disney, Arcane, sketches), which change every face alike.
CARICATURE_FOLDERS = ("stylecarigan_pairs", "webcaricature_via_dualstylegan", "warpgan")


def is_frontal(points: np.ndarray) -> bool:
    """(468, 2) image landmarks: the nose tip (1) near the midpoint of the cheeks (234, 454)."""
    width = np.linalg.norm(points[454] - points[234])
    return bool(abs(np.linalg.norm(points[1] - points[234]) - np.linalg.norm(points[1] - points[454]))
                < 2 * FRONTAL_OFFSET * width)


def landmarks_of(paths: list[Path]) -> dict[str, np.ndarray]:
    """{relative path: (468, 2) image landmarks of the largest face} for the images with a frontal face."""
    from magicmirror.errors import InputError
    from magicmirror.media.images import read_image
    from magicmirror.perception.factory import create_landmarker

    landmarker = create_landmarker(get_settings().model_dir, eyes=False)
    out = {}
    for path in paths:
        try:
            faces = landmarker.detect(read_image(path))
        except InputError:
            continue
        if faces and is_frontal(max(faces, key=lambda f: f.area).landmarks[:, :2]):
            out[str(path.relative_to(SHARED))] = max(faces, key=lambda f: f.area).landmarks[:, :2].astype(np.float64)
    return out


def log_ratios(found: dict[str, np.ndarray], mean_lm: np.ndarray) -> dict[str, np.ndarray]:
    ref = measure(mean_lm)
    return {k: np.log(measure(procrustes_2d(v, mean_lm)) / ref) for k, v in found.items()}


def pair_slopes(
    photo: dict[str, np.ndarray], cari: dict[str, np.ndarray], centre: np.ndarray
) -> tuple[np.ndarray, int]:
    """Per measure: Σ dp·dc / Σ dp² over the stylecarigan pairs (photo_N -> cari_N_*), deviations
    from the photos' mean log-ratio `centre`; and the number of pairs."""
    num, den, count = np.zeros(len(MEASURES)), np.zeros(len(MEASURES)), 0
    for key, c in cari.items():
        name = Path(key).name
        if "stylecarigan_pairs" not in key or not name.startswith("cari_"):
            continue
        person = name.split("_")[1]
        p = next((v for k, v in photo.items() if "stylecarigan_pairs" in k and Path(k).stem == f"photo_{person}"), None)
        if p is None:
            continue
        dp, dc = p - centre, c - centre
        num, den, count = num + dp * dc, den + dp * dp, count + 1
    return num / np.maximum(den, 1e-12), count


def group_statistics(lc: np.ndarray, lp: np.ndarray) -> dict[str, dict[str, float]]:
    """Per measure: the ratios' means, common (mean log-ratio shift) and spread (std ratio), from
    the log-ratios of caricatures lc (a, k) and photos lp (b, k)."""
    return {name: {"region": region, "axis": axis, "landmarks": [list(p) for p in pairs],
                   "caricature_ratio_mean": float(np.exp(lc[:, i].mean())),
                   "photo_ratio_mean": float(np.exp(lp[:, i].mean())),
                   "common": float(lc[:, i].mean() - lp[:, i].mean()),
                   "spread": float(lc[:, i].std() / max(lp[:, i].std(), 1e-9))}
            for i, (name, region, axis, pairs) in enumerate(MEASURES)}


def main() -> int:
    if not CARICATURES.is_dir():
        print(f"skipped: {CARICATURES} is absent")
        return 0
    images = sorted(p for p in CARICATURES.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES)
    cari_paths = [p for p in images if not p.name.startswith("photo_")]
    photo_paths = [p for p in images if p.name.startswith("photo_")]
    photo_paths += sorted(p for p in MULTIVIEW.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES)
    mean_lm = frontal_mean_landmarks()
    cari = log_ratios(landmarks_of(cari_paths), mean_lm)
    photo = log_ratios(landmarks_of(photo_paths), mean_lm)
    lp = np.stack(list(photo.values()))
    proper = [k for k in cari if any(f in k for f in CARICATURE_FOLDERS)]
    groups = {"caricatures": proper, "cartoons": [k for k in cari if k not in proper], "all": list(cari)}
    stats = {g: group_statistics(np.stack([cari[k] for k in keys]), lp) for g, keys in groups.items()}
    slopes, n_pairs = pair_slopes(photo, cari, lp.mean(0))
    for i, (name, region, _, _) in enumerate(MEASURES):
        stats["caricatures"][name]["pair_slope"] = float(slopes[i])
        c, t = stats["caricatures"][name], stats["cartoons"][name]
        print(
            f"{name:16s} {region:9s} photo {c['photo_ratio_mean']:.3f} | caricatures {c['caricature_ratio_mean']:.3f} "
            f"common {c['common']:+.3f} spread {c['spread']:.2f} pair slope {slopes[i]:.2f} | cartoons "
            f"{t['caricature_ratio_mean']:.3f} common {t['common']:+.3f} spread {t['spread']:.2f}"
        )
    facts = {"source": "bench/caricature_statistics.py on ../shared/fixtures/faces/caricatures "
                       "(docs/caricature-statistics.md)",
             "faces": {"caricature_images": len(cari_paths), **{g: len(k) for g, k in groups.items()},
                       "photos": len(photo), "pairs": n_pairs},
             "frontal_offset": FRONTAL_OFFSET, "statistics": stats}
    FACTS.parent.mkdir(parents=True, exist_ok=True)
    FACTS.write_text(json.dumps(facts, indent=1) + "\n")
    write_result("caricature_statistics", {**facts, "caricature_files": sorted(cari)})
    print(f"frontal faces: {facts['faces']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
