import cv2
import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from magicmirror.errors import InputError
from magicmirror.texture.style_spec import stylizer_from_spec
from magicmirror.texture.stylize import NAMED_STYLES, BuiltinStylizer, lab_statistics


def _onnx_model(path, nodes, inputs, outputs, initializers=()):
    graph = helper.make_graph(nodes, "m", inputs, outputs, initializer=list(initializers))
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


def _invert_model(path, shape):
    one = helper.make_tensor("one", TensorProto.FLOAT, [], [1.0])
    return _onnx_model(path, [helper.make_node("Sub", ["one", "x"], ["y"])],
                       [helper.make_tensor_value_info("x", TensorProto.FLOAT, shape)],
                       [helper.make_tensor_value_info("y", TensorProto.FLOAT, shape)], [one])


@pytest.mark.parametrize("name", sorted(NAMED_STYLES))
def test_named_styles_change_the_image_deterministically(astronaut, name):
    s = stylizer_from_spec(name)
    out = s.stylize(astronaut)
    assert out.shape == astronaut.shape and out.dtype == np.uint8
    assert np.abs(out.astype(int) - astronaut).mean() > 3
    np.testing.assert_array_equal(out, s.stylize(astronaut))


def test_styles_differ_from_each_other_and_random_follows_the_seed(astronaut):
    outs = {n: stylizer_from_spec(n).stylize(astronaut).astype(int) for n in NAMED_STYLES}
    names = list(outs)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert np.abs(outs[a] - outs[b]).mean() > 2, (a, b)
    r1 = stylizer_from_spec("random", seed=1).stylize(astronaut)
    np.testing.assert_array_equal(r1, stylizer_from_spec("random", seed=1).stylize(astronaut))
    assert np.abs(r1.astype(int) - stylizer_from_spec("random", seed=2).stylize(astronaut)).mean() > 2


def test_none_keeps_the_photo(astronaut):
    np.testing.assert_array_equal(stylizer_from_spec("none").stylize(astronaut), astronaut)


def test_reference_style_moves_colour_statistics_towards_the_reference(astronaut, faces_dir):
    ref_path = faces_dir / "caricatures" / "jojogan_styles" / "arcane_jinx.png"
    ref = cv2.cvtColor(cv2.imread(str(ref_path)), cv2.COLOR_BGR2RGB)
    out = stylizer_from_spec(f"reference:{ref_path}").stylize(astronaut)
    ref_mean = np.array(lab_statistics(ref)[0])
    before = np.abs(np.array(lab_statistics(astronaut)[0]) - ref_mean)[1:].sum()
    after = np.abs(np.array(lab_statistics(out)[0]) - ref_mean)[1:].sum()
    assert after < 0.6 * before


def test_bad_style_inputs_raise_input_errors(tmp_path):
    text = tmp_path / "notes.png"
    text.write_text("this is not an image")
    with pytest.raises(InputError, match="not an image"):
        stylizer_from_spec(f"reference:{text}")
    with pytest.raises(InputError, match="no such file"):
        stylizer_from_spec(f"reference:{tmp_path / 'missing.png'}")
    with pytest.raises(InputError, match="unknown"):
        stylizer_from_spec("vangogh")
    with pytest.raises(InputError, match="cannot be loaded"):
        stylizer_from_spec(f"onnx:{text}")


def test_onnx_model_runs_with_dynamic_and_fixed_sizes(astronaut, tmp_path):
    dynamic = stylizer_from_spec(f"onnx:{_invert_model(tmp_path / 'inv.onnx', [1, 3, 'h', 'w'])}")
    out = dynamic.stylize(astronaut)
    assert out.shape == astronaut.shape
    assert np.abs(out.astype(int) - (255 - astronaut.astype(int))).max() <= 1
    fixed = stylizer_from_spec(str(_invert_model(tmp_path / "fixed.onnx", [1, 128, 128, 3])))
    small = fixed.stylize(astronaut[:300, :200])
    assert small.shape == (300, 200, 3)
    assert np.abs(small.astype(int) - (255 - astronaut[:300, :200].astype(int))).mean() < 12


def test_onnx_models_with_wrong_shapes_are_refused(tmp_path):
    grey = _onnx_model(tmp_path / "grey.onnx",
                       [helper.make_node("ReduceMean", ["x"], ["y"], axes=[1], keepdims=1)],
                       [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 3, "h", "w"])],
                       [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 1, "h", "w"])])
    with pytest.raises(InputError, match="output shape"):
        stylizer_from_spec(f"onnx:{grey}")
    flat = _onnx_model(tmp_path / "flat.onnx", [helper.make_node("Identity", ["x"], ["y"])],
                       [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 3])],
                       [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 3])])
    with pytest.raises(InputError, match="input shape"):
        stylizer_from_spec(f"onnx:{flat}")


def test_builtin_stylizer_scales_with_image_size(astronaut):
    s = BuiltinStylizer(NAMED_STYLES["comic"])
    big = cv2.resize(astronaut, (1024, 1024))
    small_of_big = cv2.resize(s.stylize(big), (512, 512), interpolation=cv2.INTER_AREA)
    assert np.abs(small_of_big.astype(int) - s.stylize(astronaut)).mean() < 25


def test_skin_shading_is_removed_but_lips_keep_their_colour():
    """A skin patch with a photo's shadow across it (darker, same hue) and a lip-red patch: the
    shadow's lightness step goes, the lips stay apart from the skin."""
    from magicmirror.texture import drawn

    skin = np.array([170.0, 146.0, 150.0], np.float32)  # OpenCV 8-bit Lab
    lab = np.broadcast_to(skin, (256, 256, 3)).copy()
    lab[:, 128:, 0] -= 40.0  # the shadow: darker
    lab[:, 128:, 1:] += 2.0   # and a little redder
    lab[100:140, 40:80] = (120.0, 175.0, 150.0)  # lips
    lab += np.random.default_rng(0).normal(0, 1.0, lab.shape).astype(np.float32)
    mask = np.ones((256, 256), bool)
    out = drawn.remove_skin_shading(lab, mask, mask, 1.0, 0.25)
    step_before = lab[20:80, 140:250, 0].mean() - lab[20:80, 5:100, 0].mean()
    step_after = out[20:80, 140:250, 0].mean() - out[20:80, 5:100, 0].mean()
    assert abs(step_before) > 35 and abs(step_after) < 0.2 * abs(step_before)
    assert np.abs(out[110:130, 50:70] - lab[110:130, 50:70]).mean() < 3.0
    assert out[110:130, 50:70, 1].mean() - out[20:80, 5:100, 1].mean() > 20
