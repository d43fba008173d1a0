import numpy as np
import pytest
import trimesh

from magicmirror.facemodel.arkit import APPLE_NAMES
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
    # ARKit targets are written as Apple's 52: the two given, zero deltas for the other 50
    assert doc["meshes"][0]["extras"]["targetNames"] == list(APPLE_NAMES)
    given = {"jawOpen": mesh.deltas[0], "eyeBlinkLeft": mesh.deltas[1]}
    for name, target in zip(APPLE_NAMES, prim["targets"], strict=True):
        d = given.get(name, np.zeros_like(mesh.deltas[0]))
        np.testing.assert_allclose(read_accessor(doc, binary, target["POSITION"]), d * CM_TO_M, atol=1e-7)
    np.testing.assert_array_equal(read_accessor(doc, binary, prim["indices"]), mesh.triangles.ravel())
    scene = trimesh.load(path)
    geom = list(scene.geometry.values())[0]
    assert geom.metadata["targetNames"] == list(APPLE_NAMES)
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


def test_sparse_targets_read_back_and_blend(tmp_path):
    """Sparse morph targets (FaceMesh.sparse_targets): rows under SPARSE_ZERO_CM are left out, a
    target that moves nothing has no data at all, and reading or overwriting them gives the values."""
    from magicmirror.formats.glb import SPARSE_ZERO_CM
    from magicmirror.formats.gltf_builder import GltfBuilder

    rng = np.random.default_rng(0)
    v = rng.normal(size=(200, 3))
    tris = np.array([[i, i + 1, i + 2] for i in range(198)])
    local = np.zeros((200, 3))
    local[10:20] = rng.normal(size=(10, 3))
    local[30] = 0.5 * SPARSE_ZERO_CM
    deltas = np.stack([local, np.zeros((200, 3)), rng.normal(size=(200, 3))])
    blob = face_mesh_glb(FaceMesh(v, tris, deltas, ("a", "b", "c"), sparse_targets=True))
    dense = face_mesh_glb(FaceMesh(v, tris, deltas, ("a", "b", "c")))
    assert len(blob) < len(dense)
    doc, binary = parse_glb(blob)
    targets = [t["POSITION"] for t in doc["meshes"][0]["primitives"][0]["targets"]]
    accessors = [doc["accessors"][i] for i in targets]
    assert accessors[0]["sparse"]["count"] == 10 and "bufferView" not in accessors[0]
    assert "bufferView" not in accessors[1] and "sparse" not in accessors[1]
    assert "bufferView" in accessors[2]  # everything moves: dense is smaller
    expected = deltas.copy()
    expected[0, 30] = 0.0
    for i, want in zip(targets, expected, strict=True):
        np.testing.assert_allclose(read_accessor(doc, binary, i), want * CM_TO_M, atol=1e-7)
    builder = GltfBuilder.from_glb(blob)
    builder.overwrite_accessor(targets[0], np.ones((200, 3), np.float32))
    doc2, binary2 = parse_glb(builder.to_glb())
    np.testing.assert_array_equal(read_accessor(doc2, binary2, targets[0]), np.ones((200, 3)))
    assert "sparse" not in doc2["accessors"][targets[0]]
