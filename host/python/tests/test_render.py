"""The offline renderer: numpy image + disparity + parameters -> numpy image,
on the CPU reference backend (no device needed)."""

import numpy as np
import pytest

import depthcue


def scene(h=96, w=128, seed=7):
    """A textured picture whose left half is near (disparity 40 px) and right
    half far (4 px)."""
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 256, size=(h, w, 3), dtype=np.uint8)
    disparity = np.full((h, w), 4.0, dtype=np.float32)
    disparity[:, : w // 2] = 40.0
    return image, disparity


def detail(a):
    """Mean absolute difference of horizontal neighbours: how much fine detail."""
    a = a.astype(np.float64)
    return np.abs(np.diff(a, axis=1)).mean()


ONLY_DOF = {"contrast.enabled": False, "usm.enabled": False, "desat.enabled": False}


def test_depth_of_field_blurs_what_is_out_of_focus():
    image, disparity = scene()
    params = dict(ONLY_DOF, **{"focus.mode": "disparity", "focus.disparity_px": 40, "dof.aperture_mm": 30})
    out = depthcue.render(image, disparity, params)
    assert out.shape == image.shape and out.dtype == np.uint8 and out.flags.writeable
    w = image.shape[1]
    near_in, far_in = detail(image[:, 8 : w // 2 - 16]), detail(image[:, w // 2 + 16 : -8])
    near_out, far_out = detail(out[:, 8 : w // 2 - 16]), detail(out[:, w // 2 + 16 : -8])
    # The far half loses most of its detail; the half in focus keeps most of its.
    assert far_out < 0.5 * far_in
    assert near_out > 0.8 * near_in
    # Focused on the far half instead, the near half is the blurred one.
    out2 = depthcue.render(image, disparity, dict(ONLY_DOF, **{"focus.mode": "disparity", "focus.disparity_px": 4}))
    assert detail(out2[:, 8 : w // 2 - 16]) < 0.5 * near_in


def test_every_effect_off_returns_the_picture():
    image, disparity = scene()
    out = depthcue.render(image, disparity, ["dof.enabled=off", "contrast.enabled=off", "usm.enabled=off",
                                             "desat.enabled=off"])
    assert np.abs(out.astype(int) - image.astype(int)).max() <= 2  # the Lab round trip, nothing more


def test_a_renderer_is_reused_and_gives_the_same_frame_twice():
    image, disparity = scene()
    r = depthcue.Renderer("cpu")
    assert r.backend == "cpu" and r.note == ""
    a = r.render(image, disparity, {"dof.aperture_mm": 11.5})
    b = r.render(image, disparity, "dof.aperture_mm=11.5")
    assert np.array_equal(a, b)
    small = r.render(image[:40, :50], disparity[:40, :50])  # another size: reconfigured
    assert small.shape == (40, 50, 3)
    # A view that is not contiguous renders as its contiguous copy does.
    flipped = image[:, ::-1]
    assert np.array_equal(r.render(flipped, disparity[:, ::-1]),
                          r.render(np.ascontiguousarray(flipped), np.ascontiguousarray(disparity[:, ::-1])))


def test_refined_disparity():
    image, disparity = scene()
    disparity[10:20, 10:20] = -1  # missing: filled by the refinement
    out, refined = depthcue.render(image, disparity, refined=True)
    assert out.shape == image.shape
    assert refined.shape == disparity.shape and refined.dtype == np.float32
    assert (refined[12:18, 12:18] > 0).all()


@pytest.mark.parametrize("params, says", [
    ({"dof.aperture_mm": -1}, "dof.aperture_mm = -1"),
    ("decomposition.levels=99", "decomposition.levels = 99 is out of range [1, 8]"),
    ({"nope.x": 1}, "nope.x"),
    ("stereo.source=matcher", "'stereo.source' is a setting of the device"),
    ({"calibration": 1}, "calibration"),
])
def test_bad_parameters_name_the_field(params, says):
    image, disparity = scene(16, 16)
    with pytest.raises(depthcue.InvalidArgument) as e:
        depthcue.render(image, disparity, params)
    assert says in str(e.value)


def test_bad_inputs_raise():
    image, disparity = scene(16, 16)
    with pytest.raises(TypeError, match="uint8"):
        depthcue.render(image.astype(np.float32), disparity)
    with pytest.raises(TypeError, match="float32"):
        depthcue.render(image, disparity.astype(np.float64))
    with pytest.raises(TypeError, match="numpy array"):
        depthcue.render(image.tolist(), disparity)
    with pytest.raises(depthcue.InvalidArgument, match="shape"):
        depthcue.render(image[:, :, :2], disparity)
    with pytest.raises(depthcue.InvalidArgument, match="image's shape"):
        depthcue.render(image, disparity[:8])
    with pytest.raises(depthcue.InvalidArgument, match="shape"):
        depthcue.render(image[:0], disparity[:0])
    with pytest.raises(depthcue.InvalidArgument, match="70000x1: at most 65536 px a side"):
        depthcue.render(np.zeros((1, 70000, 3), np.uint8), np.zeros((1, 70000), np.float32))
    with pytest.raises(TypeError):
        depthcue.render(image, disparity, 42)
    with pytest.raises(depthcue.InvalidArgument, match="gpu"):
        depthcue.Renderer("gpu")


@pytest.mark.skipif(depthcue.BUILT_WITH_CUDA, reason="this build has the CUDA backend")
def test_cuda_backend_without_cuda_is_a_clear_error():
    image, disparity = scene(16, 16)
    with pytest.raises(depthcue.Unavailable) as e:
        depthcue.render(image, disparity, backend="cuda")
    assert "CUDA" in str(e.value) or "cuda" in str(e.value)
    r = depthcue.Renderer("auto")  # falls back, and says why
    assert r.backend == "cpu" and r.note


def test_write_side_by_side(tmp_path):
    image, disparity = scene(16, 24)
    out = depthcue.render(image, disparity)
    depthcue.write_side_by_side(image, out, tmp_path / "ba.ppm")
    data = (tmp_path / "ba.ppm").read_bytes()
    assert data.startswith(b"P6") and b"48 16" in data[:20]
    with pytest.raises(depthcue.InvalidArgument, match="height"):
        depthcue.write_side_by_side(image, out[:8], tmp_path / "x.ppm")
    with pytest.raises(depthcue.Error):
        depthcue.write_side_by_side(image, out, tmp_path / "none" / "x.ppm")
