import numpy as np
from scipy.spatial.transform import Rotation

from magicmirror.reconstruction.lighting import fit_lighting, sh_basis


def test_sh_basis_is_orthonormal_on_the_sphere(rng):
    n = rng.normal(size=(200_000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    phi = sh_basis(n)
    gram = phi.T @ phi * (4 * np.pi / len(n))
    np.testing.assert_allclose(gram, np.eye(9), atol=0.02)


def test_recovers_albedo_and_lighting_up_to_scale(rng):
    n_vert, n_view = 800, 4
    normals = rng.normal(size=(n_vert, 3))
    normals[:, 2] = np.abs(normals[:, 2]) + 0.5
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    rho = rng.uniform(0.3, 0.9, n_vert)
    gamma = np.array([[2.0, 0.2 * j, 0.6, 0.1, 0, 0, -0.1, 0, 0.05] for j in range(n_view)])
    # each view sees the normals rotated (a different head pose); with one shared rotation the
    # albedo would be ambiguous up to a smooth function of the normal
    turns = Rotation.from_euler("y", [[-40], [-10], [20], [45]], degrees=True).as_matrix()
    normals_cam = np.einsum("vij,nj->vni", turns, normals)
    intensity = rho[None] * np.einsum("vnk,vk->vn", sh_basis(normals_cam), gamma)
    observed = rng.random((n_view, n_vert)) < 0.8
    res = fit_lighting(intensity, observed, normals_cam)
    assert res.residual < 1e-3
    seen = observed.any(0) & (res.albedo < 1.0)  # the top 1% is clipped to 1 by design
    assert seen.sum() > 0.95 * n_vert * 0.99
    assert np.corrcoef(res.albedo[seen], rho[seen])[0, 1] > 0.995
    assert res.albedo.max() <= 1.0
