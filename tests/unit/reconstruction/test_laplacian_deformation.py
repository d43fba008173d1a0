import numpy as np
import scipy.sparse as sp

from magicmirror.reconstruction.laplacian_deformation import deform_to_points
from magicmirror.reconstruction.mesh_ops import barycentric_matrix, cotangent_laplacian


def test_constant_offset_translates_the_whole_mesh(builtin):
    v = builtin.neutral.astype(np.float64)
    idx = np.arange(0, len(v), 7)
    C = sp.csr_matrix((np.ones(len(idx)), (np.arange(len(idx)), idx)), shape=(len(idx), len(v)))
    out = deform_to_points(v, builtin.triangles, C, v[idx] + [0.5, -0.2, 0.1], np.ones(len(idx)))
    np.testing.assert_allclose(out - v, np.broadcast_to([0.5, -0.2, 0.1], v.shape), atol=1e-4)


def test_constraints_are_met_and_detail_is_kept(builtin, rng):
    v = builtin.neutral.astype(np.float64)
    C = barycentric_matrix(builtin.triangles, builtin.landmark_triangles, builtin.landmark_barycentric, len(v))
    target = C @ v + 0.3 * np.sin(C @ v / 3.0)  # a smooth deformation
    out = deform_to_points(v, builtin.triangles, C, target, np.ones(C.shape[0]), stiffness=100.0)
    assert np.abs(C @ out - target).max() < 0.02
    L = cotangent_laplacian(v, builtin.triangles)
    change = np.linalg.norm(L @ (out - v), axis=1).mean() / np.linalg.norm(L @ v, axis=1).mean()
    assert change < 0.1


def test_laplacian_is_symmetric_with_zero_row_sums(builtin):
    L = cotangent_laplacian(builtin.neutral, builtin.triangles)
    assert abs(L - L.T).max() < 1e-9
    assert np.abs(np.asarray(L.sum(axis=1))).max() < 1e-9
