import numpy as np
import pytest
import trimesh

from magicmirror.formats.glb import CM_TO_M, FaceMesh, face_mesh_glb, split_uv_seams, write_glb
from magicmirror.formats.gltf_builder import parse_glb, read_accessor
from magicmirror.formats.gltf_validation import validate_gltf, validator_available
from magicmirror.formats.obj import write_obj


@pytest.fixture
def mesh():
    rng = np.random.default_rng(0)
    # a 4×4 grid patch with two morph targets
    x, y = np.meshgrid(np.arange(4.0), np.arange(4.0))
    v = np.stack([x.ravel(), y.ravel(), np.zeros(16)], axis=1)
    tris = []
    for i in range(3):
        for j in range(3):
            a = 4 * i + j
            tris += [[a, a + 1, a + 5], [a, a + 5, a + 4]]
    deltas = rng.normal(scale=0.2, size=(2, 16, 3))
    return FaceMesh(v, np.array(tris), deltas, ("jawOpen", "eyeBlink_L"))


def test_round_trip_positions_targets_and_names(mesh, tmp_path):
    path = tmp_path / "m.glb"
    write_glb(path, mesh)
    doc, binary = parse_glb(path.read_bytes())
    prim = doc["meshes"][0]["primitives"][0]
    np.testing.assert_allclose(read_accessor(doc, binary, prim["attributes"]["POSITION"]), mesh.vertices * CM_TO_M,
                               rtol=1e-6)
    assert doc["meshes"][0]["extras"]["targetNames"] == ["jawOpen", "eyeBlink_L"]
    for target, d in zip(prim["targets"], mesh.deltas, strict=True):
        np.testing.assert_allclose(read_accessor(doc, binary, target["POSITION"]), d * CM_TO_M, atol=1e-7)
    np.testing.assert_array_equal(read_accessor(doc, binary, prim["indices"]), mesh.triangles.ravel())
    scene = trimesh.load(path)
    geom = list(scene.geometry.values())[0]
    assert geom.metadata["targetNames"] == ["jawOpen", "eyeBlink_L"]
    assert len(geom.faces) == len(mesh.triangles)


def test_textured_mesh_validates(mesh, tmp_path):
    uv = mesh.vertices[:, :2] / 3.0
    tex = np.zeros((16, 16, 3), np.uint8)
    tex[:8] = (200, 40, 40)
    path = tmp_path / "t.glb"
    write_glb(path, FaceMesh(mesh.vertices, mesh.triangles, mesh.deltas, mesh.names, uv=uv, texture=tex))
    doc, _ = parse_glb(path.read_bytes())
    assert doc["images"][0]["mimeType"] == "image/png"
    assert "TEXCOORD_0" in doc["meshes"][0]["primitives"][0]["attributes"]
    if not validator_available():
        pytest.skip("glTF validator not installed (npm ci in tools/gltf-validate)")
    plain = tmp_path / "m.glb"
    write_glb(plain, mesh)
    for p in (path, plain):
        report = validate_gltf(p)
        assert report["issues"]["numErrors"] == 0, report["issues"]["messages"]


def test_split_uv_seams_duplicates_only_seam_vertices():
    triangles = np.array([[0, 1, 2], [0, 2, 3]])
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], float)
    triangle_uv = np.array([[0, 1, 2], [4, 2, 3]])  # vertex 0 has two uvs
    vertex_of, out_uv, out_tris = split_uv_seams(triangles, uv, triangle_uv)
    assert len(vertex_of) == 5
    np.testing.assert_array_equal(vertex_of[out_tris], triangles)
    np.testing.assert_array_equal(out_uv[out_tris], uv[triangle_uv])  # bit-exact: uvs are copied, not computed


def test_glb_header_is_consistent(mesh):
    data = face_mesh_glb(mesh)
    assert data[:4] == b"glTF" and int.from_bytes(data[8:12], "little") == len(data) and len(data) % 4 == 0


def test_obj_and_mtl(mesh, tmp_path):
    write_obj(tmp_path / "m.obj", mesh.vertices, mesh.triangles, mesh.vertices[:, :2] / 3, mesh.triangles,
              texture_file="texture.png")
    text = (tmp_path / "m.obj").read_text()
    assert text.count("\nv ") == 16 and text.count("\nf ") == 18 and "mtllib m.mtl" in text
    assert "map_Kd texture.png" in (tmp_path / "m.mtl").read_text()
    loaded = trimesh.load(tmp_path / "m.obj", process=False, force="mesh")
    np.testing.assert_allclose(loaded.vertices, mesh.vertices * CM_TO_M, atol=1e-6)
