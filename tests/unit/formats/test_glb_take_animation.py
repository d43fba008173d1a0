import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.formats.glb import FaceMesh, face_mesh_glb
from magicmirror.formats.glb_animation import animate_rig_glb, blend_rig_glbs
from magicmirror.formats.gltf_builder import parse_glb, read_accessor
from magicmirror.formats.gltf_validation import validate_gltf, validator_available

FRONTAL = np.diag([1.0, -1.0, -1.0])


@pytest.fixture
def rig() -> bytes:
    rng = np.random.default_rng(1)
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.5]], float)
    deltas = rng.normal(scale=0.1, size=(3, 4, 3))
    return face_mesh_glb(FaceMesh(v, np.array([[0, 1, 2], [1, 3, 2]]), deltas,
                                  ("jawOpen", "eyeBlink_L", "mouthSmile_R")), "caricature")


def test_weights_and_rotation_round_trip_and_validate(rig, tmp_path):
    times = np.arange(5) / 30.0
    weights = np.linspace(0, 1, 10).reshape(5, 2)  # two of the rig's three targets, in another order
    yaw = Rotation.from_euler("y", np.linspace(-20, 20, 5)[:, None], degrees=True).as_matrix()
    # The head turned about glTF's up axis, as tracking reports it (model -> OpenCV camera).
    # the internal spelling (mouthSmile_R) plays on the Apple-named rig too
    translations = np.array([[0, 0, 50], [1, 0, 50], [2, 0, 50], [3, 0, 50], [4, 0, 50.0]])
    blob = animate_rig_glb(rig, times, weights, ["mouthSmile_R", "jawOpen"], FRONTAL @ yaw,
                           translations=translations)
    doc, binary = parse_glb(blob)
    anim = doc["animations"][-1]
    assert [c["target"]["path"] for c in anim["channels"]] == ["weights", "rotation", "translation"]
    np.testing.assert_allclose(read_accessor(doc, binary, anim["samplers"][0]["input"]), times, atol=1e-7)
    w = read_accessor(doc, binary, anim["samplers"][0]["output"]).reshape(5, 52)
    col = APPLE_NAMES.index
    np.testing.assert_allclose(w[:, col("jawOpen")], weights[:, 1], atol=1e-7)
    np.testing.assert_allclose(w[:, col("eyeBlinkLeft")], 0.0)     # not in the take
    np.testing.assert_allclose(w[:, col("mouthSmileRight")], weights[:, 0], atol=1e-7)
    # cm in OpenCV's camera frame -> m in glTF's, about the median (2 cm to the right)
    moved = read_accessor(doc, binary, anim["samplers"][2]["output"])
    np.testing.assert_allclose(moved[:, 0], (np.arange(5) - 2) * 0.01, atol=1e-7)
    np.testing.assert_allclose(moved[:, 1:], 0.0, atol=1e-9)
    q = read_accessor(doc, binary, anim["samplers"][1]["output"])
    # A frontal face is the identity in glTF's frame; the yaw comes back as a turn about +Y.
    np.testing.assert_allclose(Rotation.from_quat(q).as_euler("yxz", degrees=True)[:, 0],
                               np.linspace(-20, 20, 5), atol=1e-4)
    assert doc["meshes"][0]["extras"]["targetNames"] == list(APPLE_NAMES)
    if validator_available():
        path = tmp_path / "take.glb"
        path.write_bytes(blob)
        report = validate_gltf(path)
        assert report["issues"]["numErrors"] == 0, report["issues"]["messages"]


def test_quaternions_stay_on_one_hemisphere(rig):
    # A turn past 180° in small steps: the raw quaternions change sign, the stored ones must not.
    turns = Rotation.from_euler("y", np.linspace(0, 300, 21)[:, None], degrees=True).as_matrix()
    doc, binary = parse_glb(animate_rig_glb(rig, np.arange(21) / 10, np.zeros((21, 1)), ["jawOpen"],
                                            FRONTAL @ turns))
    q = read_accessor(doc, binary, doc["animations"][-1]["samplers"][1]["output"])
    assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0)


def test_refuses_unknown_names_bad_times_and_shapes(rig):
    with pytest.raises(ValueError, match="not morph targets"):
        animate_rig_glb(rig, [0.0], [[0.5]], ["noSuchShape"])
    with pytest.raises(ValueError, match="increase strictly"):
        animate_rig_glb(rig, [0.0, 0.0], [[0.1], [0.2]], ["jawOpen"])
    with pytest.raises(ValueError, match="expected"):
        animate_rig_glb(rig, [0.0, 0.1], [[0.1]], ["jawOpen"])
    with pytest.raises(ValueError, match="not a glTF"):
        animate_rig_glb(b"glTF" + b"\0" * 20, [0.0], [[0.1]], ["jawOpen"])


def test_blend_is_regular_at_0_caricature_at_1_and_linear_between(rig):
    doc_c, bin_c = parse_glb(rig)
    prim = doc_c["meshes"][0]["primitives"][0]
    wide = FaceMesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.5]], float) * 0.5,
                    np.array([[0, 1, 2], [1, 3, 2]]), np.zeros((3, 4, 3)), ("jawOpen", "eyeBlink_L", "mouthSmile_R"))
    regular = face_mesh_glb(wide, "regular")
    doc_r, bin_r = parse_glb(regular)

    def positions(blob, accessor):
        doc, binary = parse_glb(blob)
        return read_accessor(doc, binary, accessor)

    x = read_accessor(doc_r, bin_r, prim["attributes"]["POSITION"])
    y = read_accessor(doc_c, bin_c, prim["attributes"]["POSITION"])
    for s in (0.0, 0.5, 1.0, 2.0):
        blob = blend_rig_glbs(regular, rig, s)
        np.testing.assert_allclose(positions(blob, prim["attributes"]["POSITION"]), x + s * (y - x), atol=1e-6)
        target = positions(blob, prim["targets"][0]["POSITION"])
        np.testing.assert_allclose(target, s * read_accessor(doc_c, bin_c, prim["targets"][0]["POSITION"]), atol=1e-6)
        normals = positions(blob, prim["attributes"]["NORMAL"])
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
    other = face_mesh_glb(FaceMesh(wide.vertices[:3], wide.triangles[:1], wide.deltas[:1, :3], ("jawOpen",)))
    with pytest.raises(ValueError, match="differ"):
        blend_rig_glbs(other, rig, 0.5)
