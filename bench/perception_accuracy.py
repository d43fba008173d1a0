"""Landmark accuracy on 68-point ground truth: mean error / inter-ocular distance (outer eye corners).

Ground truth (../shared/fixtures/faces/groundtruth): human-annotated 300-W and 300-VW .pts files (the
acceptance figure), 300W-LP (mmpose json), AFLW2000-3D (pt3d_68, fitted 3D points: its jaw line is
not the visible outline) and PASCAL faces with dlib-predicted pseudo ground truth. .pts and .mat
coordinates are 1-based pixel centres, dlib's 0-based; all are moved to the continuous image frame
of docs/conventions.md. A detected face is matched to the annotation whose box centre it is nearest.

`python -m bench.perception_accuracy` prints the figures (writes nothing by itself; bench.perception
includes them in bench/results/perception.json). `--fit-map` measures the 468 -> 68 map committed in
magicmirror/perception/ibug68.py. Because the map is fitted on the same annotations, the acceptance
figure is leave-one-sequence-out: each 300-W / 300-VW face is scored with a map fitted without it.
"""

from __future__ import annotations

import argparse
import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magicmirror.settings import get_settings

GROUNDTRUTH = Path(__file__).resolve().parents[1].parent / "shared/fixtures/faces/groundtruth"
HELD_OUT = ("300w", "300vw")
# AFLW2000-3D's jaw points are fitted 3D model points, another convention, so it is not fitted on.
FIT_SETS = ("300w", "300vw", "300wlp", "dlib-pseudo")


@dataclass
class Annotated:
    """One annotated face: dataset, image path, points (68, 2) float64 continuous image pixels."""

    dataset: str
    image: Path
    points: np.ndarray


def _read_pts(path: Path) -> np.ndarray:
    lines = path.read_text().splitlines()
    start = lines.index("{") + 1
    pts = np.array([[float(v) for v in line.split()] for line in lines[start:start + 68]])
    return pts - 0.5


def load_groundtruth(root: Path = GROUNDTRUTH) -> list[Annotated]:
    """Every 68-point annotation found under root (empty if root is absent)."""
    out: list[Annotated] = []
    for pts in sorted(root.glob("mmpose_300w/*.pts")):
        out.append(Annotated("300w", pts.with_suffix(".png"), _read_pts(pts)))
    for pts in sorted(root.glob("mmpose_300vw/*/annot/*.pts")):
        out.append(Annotated("300vw", pts.parent.parent / "imgs" / (pts.stem + ".jpg"), _read_pts(pts)))
    lp = root / "mmpose_300wlp/test_300wlp.json"
    if lp.is_file():
        d = json.loads(lp.read_text())
        files = {im["id"]: im["file_name"] for im in d["images"]}
        for a in d["annotations"]:
            kp = np.asarray(a["keypoints"], float).reshape(68, 3)[:, :2]
            out.append(Annotated("300wlp", lp.parent / files[a["image_id"]], kp))
    try:
        from scipy.io import loadmat
    except ImportError:  # pragma: no cover - scipy is a dependency
        loadmat = None
    for mat in sorted(root.glob("aflw2000_3d_prnet/*.mat")) if loadmat else []:
        pts = loadmat(str(mat))["pt3d_68"][:2].T - 0.5
        out.append(Annotated("aflw2000-3d", mat.with_suffix(".jpg"), pts))
    for xml in sorted(root.glob("dlib_faces_pseudo/*_with_face_landmarks.xml")):
        for image in ET.parse(xml).getroot().iter("image"):
            for box in image.iter("box"):
                parts = sorted(box.iter("part"), key=lambda p: int(p.get("name")))
                if len(parts) != 68:
                    continue
                pts = np.array([[float(p.get("x")), float(p.get("y"))] for p in parts]) + 0.5
                out.append(Annotated("dlib-pseudo", xml.parent / image.get("file"), pts))
    return out


def inter_ocular(points68: np.ndarray) -> float:
    """Distance between the outer eye corners (iBUG 36 and 45), the 300-W normaliser."""
    return float(np.linalg.norm(points68[36] - points68[45]))


def match_faces(samples: list[Annotated], landmarker) -> list[tuple[Annotated, np.ndarray | None]]:
    """Each annotation with the (468, 3) landmarks of the detected face nearest it, or None (missed)."""
    from magicmirror.media import read_image

    by_image: dict[Path, list[Annotated]] = {}
    for s in samples:
        by_image.setdefault(s.image, []).append(s)
    out = []
    for image_path, group in by_image.items():
        faces = landmarker.detect(read_image(image_path))
        for s in group:
            centre, iod = s.points.mean(axis=0), inter_ocular(s.points)
            best = None
            if faces:
                d = [np.linalg.norm(f.landmarks[:, :2].mean(axis=0) - centre) for f in faces]
                i = int(np.argmin(d))
                best = faces[i].landmarks if d[i] < iod else None
            out.append((s, best))
    return out


def nme(pairs: list[tuple[Annotated, np.ndarray]], index=None, offsets=None) -> np.ndarray:
    """(n,) mean point error / inter-ocular distance per face, with the given (default: committed) map."""
    from magicmirror.perception.ibug68 import IBUG68_FROM_MESH, IBUG68_OFFSETS, ibug68_points

    index = IBUG68_FROM_MESH if index is None else index
    offsets = IBUG68_OFFSETS if offsets is None else offsets
    return np.array([np.linalg.norm(ibug68_points(lm, offsets, index) - s.points, axis=1).mean()
                     / inter_ocular(s.points) for s, lm in pairs])


def _sequence(s: Annotated) -> tuple[str, str]:
    """Frames of one 300-VW video are one group, so a left-out face has no near-twin in the fit."""
    return s.dataset, s.image.parent.parent.name if s.dataset == "300vw" else s.image.name


def fit(pairs: list[tuple[Annotated, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    from magicmirror.perception.ibug68 import fit_ibug68

    chosen = [(s, lm) for s, lm in pairs if s.dataset in FIT_SETS]
    return fit_ibug68([lm for _, lm in chosen], [s.points for s, _ in chosen])


def leave_one_out(pairs: list[tuple[Annotated, np.ndarray]]) -> np.ndarray:
    """(n_held_out,) NME of each 300-W / 300-VW face with the map refitted without its sequence."""
    out = []
    for s, lm in pairs:
        if s.dataset in HELD_OUT:
            index, offsets = fit([p for p in pairs if _sequence(p[0]) != _sequence(s)])
            out.append(nme([(s, lm)], index, offsets)[0])
    return np.array(out)


def accuracy_report(landmarker) -> dict:
    """Per dataset {"faces", "missed", "nme_iod", "nme_iod_max"} with the committed map, plus
    "held_out" (300-W + 300-VW .pts) with the committed map (fitted on them too) and
    "held_out_leave_one_out" (map refitted without each face's sequence: the honest figure)."""
    matched = match_faces(load_groundtruth(), landmarker)
    found = [(s, lm) for s, lm in matched if lm is not None]
    names = list(dict.fromkeys(s.dataset for s, _ in matched)) + ["held_out"]
    report: dict[str, dict] = {}
    for name in names:
        members = HELD_OUT if name == "held_out" else (name,)
        total = sum(s.dataset in members for s, _ in matched)
        group = [(s, lm) for s, lm in found if s.dataset in members]
        e = nme(group) if group else np.array([np.nan])
        report[name] = {"faces": total, "missed": total - len(group),
                        "nme_iod": round(float(e.mean()), 5), "nme_iod_max": round(float(e.max()), 5)}
    loo = leave_one_out(found)
    report["held_out_leave_one_out"] = {"faces": len(loo), "missed": report["held_out"]["missed"],
                                        "nme_iod": round(float(loo.mean()), 5),
                                        "nme_iod_max": round(float(loo.max()), 5)}
    return report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fit-map", action="store_true", help="measure and print the 468 -> 68 map")
    args = parser.parse_args()
    from magicmirror.perception import create_landmarker

    landmarker = create_landmarker(get_settings().model_dir, threads=1)
    if args.fit_map:
        found = [(s, lm) for s, lm in match_faces(load_groundtruth(), landmarker) if lm is not None]
        index, offsets = fit(found)
        print(f"fitted on {sum(s.dataset in FIT_SETS for s, _ in found)} faces")
        print("IBUG68_FROM_MESH = (" + ", ".join(str(int(i)) for i in index) + ")")
        print("IBUG68_OFFSETS = np.array([" + ", ".join(f"[{x:.3f}, {y:.3f}]" for x, y in offsets) + "])")
        return
    for name, r in accuracy_report(landmarker).items():
        print(f"{name:>22}: {r['faces']:3d} faces, {r['missed']} missed, NME/IOD {r['nme_iod'] * 100:.2f}% "
              f"(max {r['nme_iod_max'] * 100:.2f}%)")


if __name__ == "__main__":
    main()
