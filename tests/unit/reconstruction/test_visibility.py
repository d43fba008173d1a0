import numpy as np

from magicmirror.reconstruction.mesh_ops import vertex_normals
from magicmirror.reconstruction.visibility import visible_vertices


def test_frontal_view_sees_the_face_and_profile_hides_the_far_cheek(builtin, cameras):
    v = builtin.neutral.astype(np.float64)
    n = vertex_normals(v, builtin.triangles)
    front, side = cameras((0, 70))
    vis_front = visible_vertices(v, n, builtin.triangles, front)
    vis_side = visible_vertices(v, n, builtin.triangles, side)
    assert vis_front.mean() > 0.7
    # turned 70° towards the subject's left (+X seen from +Z turns away): one side vanishes
    left, right = v[:, 0] > 3.0, v[:, 0] < -3.0
    assert vis_side[left].mean() < 0.3 < vis_side[right].mean() or vis_side[right].mean() < 0.3 < vis_side[left].mean()


def test_occluder_in_front_hides_vertices_behind_it(builtin, cameras):
    v = builtin.neutral.astype(np.float64)
    n = vertex_normals(v, builtin.triangles)
    cam = cameras((0,))[0]
    # a copy of the face 3 cm nearer the camera, shrunk, hides the centre of the original
    near = v * 0.5 + np.array([0.0, 0.0, 3.0])
    all_v = np.concatenate([v, near])
    tris = np.concatenate([builtin.triangles, builtin.triangles + len(v)])
    vis = visible_vertices(all_v, vertex_normals(all_v, tris), tris, cam)
    centre = np.linalg.norm(v[:, :2], axis=1) < 2.0
    assert vis[len(v):].mean() > 0.7
    assert vis[:len(v)][centre].mean() < 0.2
    assert visible_vertices(v, n, builtin.triangles, cam)[centre].mean() > 0.8
