"""The whole-head outputs of an avatar: the head built around b0, its texture, the named meshes of
regular.glb / caricature.glb (head, eye_L, eye_R, teeth, tongue) and their renders.

Orchestration over facemodel.head (geometry, follow map), texture.head_fill (head texture) and
formats.glb; the face itself stays as reconstructed and textured. Every head vertex carries its
follow map in the GLB (mesh.extras.followIndex / followWeight, followK per vertex, indices into
the face's vertices), so a client given only the face's vertices (the live wire) moves the whole
head: p = rest + sum_k w_k (face[j_k] - rest_face[j_k]).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from magicmirror.facemodel.head import Head, HeadPart, atlas_uv, build_head, face_loops
from magicmirror.formats.glb import FaceMesh, split_uv_seams, write_parts_glb
from magicmirror.reconstruction.head_silhouette import (
    SilhouetteFit,
    fit_head_silhouettes,
    head_mask,
)
from magicmirror.texture.head_fill import (
    HeadTexture,
    TexelMap,
    free_texel_spot,
    head_texture,
    pad_head_texture,
    texture_at_texels,
    uv_texel_map,
)
from magicmirror.texture.head_render import (
    HEAD_RENDER_YAWS,
    TexturedMesh,
    merge_meshes,
    render_merged,
)
from magicmirror.texture.head_style import face_tone_map, style_like_face

CARICATURE_YAWS = {k: v for k, v in HEAD_RENDER_YAWS.items() if k != "back"}
RENDER_SIZE = 512


@dataclass
class HeadAssets:
    """head: the geometry around the regular b0; b0 (n_face, 3) it was built on; atlas (S, 2S, 3)
    uint8 [face texture | head texture] or None (untextured); uv / triangle_uv: the head part's
    atlas coordinates; head_texture: the head half's figures; texels: see below."""

    head: Head
    b0: np.ndarray
    atlas: np.ndarray | None
    uv: np.ndarray
    triangle_uv: np.ndarray
    head_texture: HeadTexture | None
    silhouettes: SilhouetteFit | None = None
    texels: TexelMap | None = None  # the head half's texel layout when it is the pack's own uv (ICT)
    sparse_targets: bool = False    # the GLB's morph targets as sparse accessors (formats.glb.FaceMesh)

    def summary(self, view_names: list[str] | None = None) -> dict:
        fit = self.silhouettes
        name = (lambda i: view_names[i]) if view_names else (lambda i: i)
        return {"parts": {p.name: {"vertices": int(len(p.vertices)), "triangles": int(len(p.triangles))}
                          for p in self.head.parts},
                "eye_radius_cm": round(self.head.eye_radius, 3),
                "texture": self.head_texture.summary() if self.head_texture is not None else None,
                "silhouette_views": [name(i) for i in fit.views_used] if fit else [],
                "silhouette_rejected": {str(name(i)): why for i, why in fit.rejected.items()} if fit else {},
                "silhouette_iou_before": [round(x, 4) for x in fit.iou_before] if fit else [],
                "silhouette_iou_after": [round(x, 4) for x in fit.iou_after] if fit else []}


def has_face_holes(b0: np.ndarray, triangles: np.ndarray) -> bool:
    """Whether the face mesh is a disc with eye and mouth holes that a head can be grown around."""
    try:
        face_loops(np.asarray(b0, np.float64), np.asarray(triangles))
    except Exception:  # noqa: BLE001 - any topology the head builder does not know keeps the face only
        return False
    return len(b0) >= 468


def _corner_colour(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(m, 3) float RGB of a texture (row 0 at v = 1) at (m, 2) uv."""
    size = texture.shape[0]
    px = np.clip((uv[:, 0] * size).astype(int), 0, size - 1)
    py = np.clip(((1.0 - uv[:, 1]) * size).astype(int), 0, size - 1)
    return texture[py, px].astype(np.float64)


def _outline_colours(head: Head, b0: np.ndarray, triangles: np.ndarray, texture) -> np.ndarray:
    """(N + 1, 3) the face texture's colour at the outline vertex nearest each head azimuth."""
    loop = face_loops(b0, triangles).outline
    corner_of = {}
    for f, tri in enumerate(np.asarray(triangles)):
        for c, vtx in enumerate(tri):
            corner_of.setdefault(int(vtx), (f, c))
    uvs = np.array([texture.uv[texture.triangle_uv[corner_of[int(v)]]] for v in loop])
    colours = _corner_colour(texture.texture, uvs)
    nearest = np.argmin(np.linalg.norm(head.grid[0][:, None] - b0[loop][None], axis=-1), axis=1)
    return colours[nearest]


def iris_colour(images, cameras, b0: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """(3,) RGB: the iris, as the median of the eye opening's darker pixels (between the 10th and
    45th lightness percentiles: above the pupil and lashes, below the sclera) in the most frontal view."""
    best = int(np.argmax([cam.view_direction(b0[loop].mean(axis=0))[2] for cam in cameras]))
    pix, _ = cameras[best].project(b0[loop])
    mask = np.zeros(images[best].shape[:2], np.uint8)
    cv2.fillPoly(mask, [np.round(pix).astype(np.int32)], 1)
    pixels = images[best][mask > 0].astype(np.float64)
    if len(pixels) < 10:
        return np.array([92.0, 64.0, 44.0])
    light = pixels.mean(axis=1)
    lo, hi = np.percentile(light, [10, 45])
    pick = pixels[(light >= lo) & (light <= hi)]
    return np.median(pick, axis=0) if len(pick) else np.median(pixels, axis=0)


def cut_points(head: Head) -> np.ndarray:
    """(m, 3) the head's vertices at the chin's height: where its silhouette is compared down to."""
    v = head.part("head").vertices
    return v[np.abs(v[:, 1] - head.chin_y) < 0.6]


def fit_to_silhouettes(head: Head, cameras, probabilities) -> tuple[Head, SilhouetteFit]:
    """The head's outline fitted to the views' person masks ((H, W) probability, or None where
    segmentation failed)."""
    from magicmirror.facemodel.head import laplacian

    part = head.part("head")
    masks = [None if p is None else head_mask(p, cam, cut_points(head))
             for p, cam in zip(probabilities, cameras, strict=True)]
    # Only the skull above the ears' lower half votes: lower down, a three-quarter view's outline
    # behind the head is the neck and collar. The smoothness term carries the fit down to the
    # still neck cut.
    voters = part.vertices[:, 1] > head.shape.ear_centre[1] - 0.5 * head.shape.ear_axes[1]
    fit = fit_head_silhouettes(part.vertices, part.triangles, head.movable(),
                               laplacian(len(part.vertices), part.triangles), cameras, masks, voters)
    return head.with_head_vertices(fit.vertices), fit


def build_head_assets(images, cameras, b0: np.ndarray, triangles: np.ndarray, texture,
                      landmarks: np.ndarray | None = None, person_masks=None) -> HeadAssets:
    """The head around b0 (n, 3) cm, fitted to the photos' person masks when given (one (H, W)
    probability or None per view) and textured from the photos when `texture` (a TextureResult
    of the face) is given; landmarks (468, 3): MediaPipe's points on b0 (default: b0's first 468)."""
    b0 = np.asarray(b0, np.float64)
    loops = face_loops(b0, triangles)
    iris = iris_colour(images, cameras, b0, loops.eye_l) if images else np.array([92.0, 64.0, 44.0])
    head = build_head(b0, triangles, landmarks, eye_colour=iris)
    fit = None
    if person_masks is not None:
        head, fit = fit_to_silhouettes(head, cameras, person_masks)
    if texture is None:
        # no face texture: the face's corners all address the middle of the face half
        uv, tri_uv = atlas_uv(head, np.full((len(b0), 2), 0.5), np.asarray(triangles))
        return HeadAssets(head, b0, None, uv, tri_uv, None, fit)
    uv, tri_uv = atlas_uv(head, texture.uv, texture.triangle_uv)
    face = texture.face_mask
    skin = (
        np.median(texture.photo_texture[face], axis=0).astype(np.float64) if face.any() else np.array([200.0, 160, 140])
    )
    outline = _outline_colours(head, b0, triangles, texture)
    size = texture.texture.shape[0]
    tone = face_tone_map(texture.photo_texture, texture.texture, face) if texture.style != "none" else None
    restyle = (lambda rgb, hair_rgb: style_like_face(rgb, tone, hair_rgb)) if tone is not None else None
    head_tex = head_texture(images, cameras, head, head.part("head").vertices, outline, skin,
                            person_masks=person_masks, restyle=restyle)
    half = pad_head_texture(head_tex.texture, size)
    return HeadAssets(head, b0, np.concatenate([texture.texture, half], axis=1), uv, tri_uv, head_tex, fit)


CAVITY_MAX_TEXELS = 12  # radius of the sockets' dark disc in a pack's own head uv


def _vertex_colours(b0: np.ndarray, triangles: np.ndarray, texture, vertices: np.ndarray) -> np.ndarray:
    """(m, 3) float RGB of the face texture at face vertices (m,) (each at one of its corners)."""
    corner_of = {}
    for f, tri in enumerate(np.asarray(triangles)):
        for c, vtx in enumerate(tri):
            corner_of.setdefault(int(vtx), (f, c))
    uvs = np.array([texture.uv[texture.triangle_uv[corner_of[int(v)]]] for v in vertices])
    return _corner_colour(texture.texture, uvs)


def build_ict_head_assets(images, cameras, b0: np.ndarray, model, source, texture, landmarks: np.ndarray,
                          person_masks=None) -> HeadAssets:
    """The ICT pack's own head (facemodel.ict_head) around b0 (n, 3) cm, fitted to the person masks
    like the generated head, its head-and-neck textured from the photos in ICT's own head uv (the
    atlas's right half; the sockets take a dark disc where that uv leaves room). model: the ICT
    FaceModel; source: its IctHeadSource; texture: the face's TextureResult or None."""
    from magicmirror.facemodel.ict_head import build_ict_head

    b0 = np.asarray(b0, np.float64)
    loops = face_loops(b0, model.triangles)
    iris = iris_colour(images, cameras, b0, loops.eye_l) if images else np.array([92.0, 64.0, 44.0])
    head = build_ict_head(b0, model, source, landmarks, eye_colour=iris)
    fit = None
    if person_masks is not None:
        head, fit = fit_to_silhouettes(head, cameras, person_masks)
    part = head.part("head")
    n_face_tris = len(model.triangles)
    own_uv = np.asarray(source.head_uv, np.float64) - np.array([1.0, 0.0])  # ICT's head tile -> [0, 1]
    socket = np.asarray(source.head_socket, bool)
    size = texture.texture.shape[0] if texture is not None else 1024
    spot, free = free_texel_spot(own_uv[~socket], size)
    own_uv[socket] = spot
    face_corners = (np.asarray(texture.uv)[np.asarray(texture.triangle_uv)] if texture is not None
                    else np.full((n_face_tris, 3, 2), 0.5))
    corners = np.concatenate([face_corners * np.array([0.5, 1.0]), np.stack([0.5 + 0.5 * own_uv[..., 0],
                                                                               own_uv[..., 1]], axis=-1)])
    unique, inverse = np.unique(np.round(corners.reshape(-1, 2), 7), axis=0, return_inverse=True)
    uv, tri_uv = unique.astype(np.float32), inverse.reshape(-1, 3).astype(np.int64)
    if texture is None:
        return HeadAssets(head, b0, None, uv, tri_uv, None, fit, sparse_targets=True)
    face = texture.face_mask
    skin = (
        np.median(texture.photo_texture[face], axis=0).astype(np.float64) if face.any() else np.array([200.0, 160, 140])
    )
    outline_rgb = _vertex_colours(b0, model.triangles, texture, loops.outline)
    rest = part.triangles[n_face_tris:]
    texels = uv_texel_map(part.vertices, rest[~socket], own_uv[~socket], size, part.vertices[loops.outline],
                          outline_rgb, spot, min(free - 1.0, CAVITY_MAX_TEXELS))
    tone = face_tone_map(texture.photo_texture, texture.texture, face) if texture.style != "none" else None
    restyle = (lambda rgb, hair_rgb: style_like_face(rgb, tone, hair_rgb)) if tone is not None else None
    head_tex = texture_at_texels(images, cameras, head, part.vertices, texels, skin, person_masks, restyle)
    return HeadAssets(head, b0, np.concatenate([texture.texture, head_tex.texture], axis=1), uv, tri_uv, head_tex,
                      fit, texels, sparse_targets=True)


def posed_parts(assets: HeadAssets, face: np.ndarray, weights: dict[str, float] | None = None) -> list[np.ndarray]:
    """Each part's vertices (n_part, 3) cm for a face shape `face` (n_face, 3) (any weights already
    applied to it) plus the parts' own targets at `weights` (eyeLook*, tongueOut)."""
    displacement = np.asarray(face, np.float64) - assets.b0
    out = []
    for part in assets.head.parts:
        v = part.vertices + part.follow(displacement)
        for name, w in (weights or {}).items():
            if name in part.targets:
                v = v + w * part.targets[name]
        out.append(v)
    return out


def _part_deltas(part: HeadPart, deltas: np.ndarray, names: tuple[str, ...], keep_all: bool):
    """(names, (k', n, 3) deltas) of one part: the followed face deltas plus its own targets."""
    out_names, out = [], []
    followed = part.follow(deltas)  # all names at once: the same sums as name by name, a third faster
    for i, name in enumerate(names):
        d = followed[i] + part.targets.get(name, 0.0)
        if keep_all or np.abs(d).max(initial=0.0) > part.min_target_cm:
            out_names.append(name)
            out.append(d)
    for name, d in part.targets.items():
        if name not in names:
            out_names.append(name)
            out.append(d)
    return tuple(out_names), np.asarray(out).reshape(len(out), len(part.vertices), 3)


def _follow_extras(part: HeadPart, vertex_of: np.ndarray, n_face: int) -> dict:
    index, weight = part.follow_index[vertex_of], np.round(part.follow_weight[vertex_of], 5)
    return {"followK": int(index.shape[1]), "followIndex": index.ravel().tolist(),
            "followWeight": weight.ravel().tolist(), "followFaceCount": int(n_face)}


def glb_parts(assets: HeadAssets, face: np.ndarray, deltas: np.ndarray, names: tuple[str, ...]
              ) -> list[tuple[str, FaceMesh]]:
    """The named meshes for a face shape (n_face, 3) with its blendshape deltas (k, n_face, 3):
    the head keeps every name (the rig's morph targets), other parts the targets that move them."""
    positions = posed_parts(assets, face)
    n_face = len(assets.b0)
    out = []
    for part, v in zip(assets.head.parts, positions, strict=True):
        part_names, part_deltas = _part_deltas(part, deltas, names, keep_all=part.name == "head")
        if part.name == "head":
            vertex_of, uv, tris = split_uv_seams(part.triangles, assets.uv, assets.triangle_uv)
            texture = assets.atlas
        else:
            corner_uv, corner_of = np.unique(np.round(part.uv.reshape(-1, 2), 6), axis=0, return_inverse=True)
            vertex_of, uv, tris = split_uv_seams(part.triangles, corner_uv, corner_of.reshape(-1, 3))
            texture = part.texture
        mesh = FaceMesh(v[vertex_of], tris, part_deltas[:, vertex_of], part_names, uv=uv, texture=texture,
                        source_vertex=vertex_of, extras=_follow_extras(part, vertex_of, n_face),
                        sparse_targets=assets.sparse_targets)
        out.append((part.name, mesh))
    return out


def textured_meshes(assets: HeadAssets, positions: list[np.ndarray]) -> list[TexturedMesh]:
    """The parts at `positions` as TexturedMesh for texture.head_render."""
    atlas = assets.atlas if assets.atlas is not None else np.full((4, 8, 3), 200, np.uint8)
    out = []
    for part, v in zip(assets.head.parts, positions, strict=True):
        if part.name == "head":
            out.append(TexturedMesh(v, part.triangles, assets.uv[assets.triangle_uv], atlas))
        else:
            out.append(TexturedMesh(v, part.triangles, part.uv, part.texture))
    return out


def head_renders(assets: HeadAssets, face: np.ndarray, yaws: dict[str, float], size: int = RENDER_SIZE
                 ) -> dict[str, np.ndarray]:
    """{view name: (size, size, 3) uint8 RGB} renders of the whole head at a face shape."""
    merged = merge_meshes(textured_meshes(assets, posed_parts(assets, face)))
    frame = assets.head.part("head").vertices
    return {name: render_merged(merged, yaw, 0.0, size, frame_vertices=frame)[0] for name, yaw in yaws.items()}


def _png(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("image could not be encoded as PNG")
    return buf.tobytes()


def write_head_outputs(out_dir: Path, assets: HeadAssets, face: np.ndarray, deltas: np.ndarray,
                       names: tuple[str, ...], glb_name: str, render_prefix: str, yaws: dict[str, float]) -> None:
    """Write DIR/<glb_name> (the named meshes) and DIR/<render_prefix>_<view>.png."""
    out_dir = Path(out_dir)
    write_parts_glb(out_dir / glb_name, glb_parts(assets, face, deltas, tuple(names)))
    for view, image in head_renders(assets, face, yaws).items():
        path = out_dir / f"{render_prefix}_{view}.png"
        tmp = path.with_name(path.name + ".part")
        tmp.write_bytes(_png(image))
        tmp.replace(path)
