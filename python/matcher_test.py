# superncn.Matcher: extract / match on real images, the command's options, and errors raised, never a crash.
import subprocess

import numpy as np
import pytest

import superncn
from conftest import BINARY_DIR, COURBEVOIE, shared_data

DAY, MORNING = "20131007_155702.jpg", "20131016_075706.jpg"


@pytest.fixture(scope="module")
def day(matcher):
    """The features of one courbevoie photo, extracted from its path."""
    return matcher.extract(shared_data(COURBEVOIE) / DAY)


def test_extract_gives_keypoints_in_colmap_convention(day):
    image = superncn.read_image(shared_data(COURBEVOIE) / DAY)
    features = day
    height, width = image.shape
    assert image.dtype == np.uint8 and features.image_size == (width, height)
    assert features.keypoints.dtype == np.float32 and features.keypoints.shape == (len(features), 2)
    assert features.scores.dtype == np.float32 and features.scores.shape == (len(features),)
    assert len(features) > 200
    # COLMAP's convention: the image covers [0, W] x [0, H]; pixel centres at +0.5.
    assert (features.keypoints >= 0).all()
    assert (features.keypoints[:, 0] <= width).all() and (features.keypoints[:, 1] <= height).all()
    assert ((features.scores >= 0) & (features.scores <= 1)).all()


def test_path_gray_and_rgb_arrays_give_the_same_keypoints(matcher, day):
    gray = superncn.read_image(shared_data(COURBEVOIE) / DAY)
    reference = day.keypoints
    np.testing.assert_array_equal(matcher.extract(gray).keypoints, reference)
    np.testing.assert_array_equal(matcher.extract(gray[:, :, None]).keypoints, reference)
    # Equal channels convert to the same gray; a strided (non-contiguous) view is accepted too.
    rgb = np.repeat(gray[:, :, None], 3, axis=2)
    np.testing.assert_array_equal(matcher.extract(rgb).keypoints, reference)
    wide = np.zeros((gray.shape[0], gray.shape[1] * 2), np.uint8)
    wide[:, ::2] = gray
    np.testing.assert_array_equal(matcher.extract(wide[:, ::2]).keypoints, reference)


def test_a_mask_removes_the_keypoints_where_it_is_zero(matcher, day):
    path = shared_data(COURBEVOIE) / DAY
    whole = day
    mask = np.full(superncn.read_image(path).shape, 255, np.uint8)
    mask[:, : mask.shape[1] // 2] = 0
    masked = matcher.extract(path, mask=mask)
    kept = whole.keypoints[:, 0] >= mask.shape[1] // 2
    assert 0 < len(masked) < len(whole)
    np.testing.assert_array_equal(masked.keypoints, whole.keypoints[kept])
    with pytest.raises(ValueError, match="mask is 10x10"):
        matcher.extract(path, mask=np.zeros((10, 10), np.uint8))


def test_matches_of_a_static_webcam_follow_the_identity(matcher, day):
    # courbevoie is a static camera: the ground-truth homography between two of its images is the identity (~2 px).
    a, b = day, matcher.extract(shared_data(COURBEVOIE) / MORNING)
    matches, scores = matcher.match(a, b)
    assert matches.dtype == np.int32 and matches.shape[1] == 2 and scores.shape == (len(matches),)
    assert scores.dtype == np.float32 and len(matches) >= 50
    assert (matches[:, 0] < len(a)).all() and (matches[:, 1] < len(b)).all() and (matches >= 0).all()
    errors = np.linalg.norm(a.keypoints[matches[:, 0]] - b.keypoints[matches[:, 1]], axis=1)
    assert np.mean(errors < 4) > 0.5, f"{np.mean(errors < 4):.2f} of {len(matches)} matches within 4 px"
    # An image against itself: its own keypoints.
    self_matches, _ = matcher.match(a, a)
    assert np.mean(self_matches[:, 0] == self_matches[:, 1]) > 0.95


def test_options_are_the_commands_flags():
    defaults = superncn.matcher_defaults()
    assert "max_image_size" in defaults and "consensus" in defaults
    help_text = subprocess.run([str(BINARY_DIR / "colmap_plugin/superncn_colmap_match"), "--help"],
                               capture_output=True, text=True, check=True).stdout
    for name, default in defaults.items():
        line = next((l for l in help_text.splitlines() if l.strip().startswith(f"--{name} ")), None)
        assert line is not None, f"{name} is not a flag of superncn_colmap_match"
        if default:
            assert f"={default} " in line + " ", line  # CLI11 prints "--name TYPE=default"
    m = superncn.Matcher(max_image_size=320, consensus="dense", merge_max_ratio=0.9)
    assert "max_image_size=320" in m.extraction_stamp
    assert "consensus=dense" in m.matching_stamp and "merge_max_ratio=0.9" in m.matching_stamp


@pytest.mark.parametrize("options, message", [
    ({"max_image_size": -5}, "max_image_size"),
    ({"consensus": "bogus"}, "sparse"),
    ({"no_such_option": 1}, "no_such_option"),
    ({"keypoint_nms_radius": "three"}, "keypoint_nms_radius"),
])
def test_bad_options_raise_value_error_naming_them(options, message):
    with pytest.raises(ValueError, match=message):
        superncn.Matcher(**options)


def test_missing_weights_raise_naming_the_file(tmp_path):
    with pytest.raises(superncn.CheckpointError, match="missing.pt") as raised:
        superncn.Matcher(weights=str(tmp_path / "missing.pt"))
    assert isinstance(raised.value, superncn.InputError) and isinstance(raised.value, ValueError)


def test_bad_images_raise_with_the_reason(matcher, tmp_path):
    with pytest.raises(TypeError, match="dtype float64"):
        matcher.extract(np.zeros((64, 64)))
    with pytest.raises(TypeError, match="numpy array"):
        matcher.extract([[0, 1], [2, 3]])
    with pytest.raises(ValueError, match="empty"):
        matcher.extract(np.zeros((0, 64), np.uint8))
    with pytest.raises(ValueError, match="shape"):
        matcher.extract(np.zeros((64, 64, 2), np.uint8))
    text = tmp_path / "notes.jpg"
    text.write_text("not an image")
    with pytest.raises(ValueError, match="notes.jpg: cannot decode image"):
        matcher.extract(text)
    # A problem of the file, not of the call: its own class, still a ValueError.
    assert issubclass(superncn.ImageDataError, ValueError)
    with pytest.raises(superncn.ImageDataError, match="missing.jpg: cannot decode image"):
        matcher.extract(tmp_path / "missing.jpg")
    whole = (shared_data(COURBEVOIE) / DAY).read_bytes()
    truncated = tmp_path / "truncated.jpg"
    truncated.write_bytes(whole[: len(whole) // 2])
    with pytest.raises(ValueError, match="truncated.jpg: corrupt or truncated JPEG"):
        matcher.extract(truncated)


def test_tiny_and_flat_images_give_no_crash(matcher):
    for shape in [(1, 1), (15, 40), (16, 16), (64, 64, 3)]:
        features = matcher.extract(np.full(shape, 128, np.uint8))
        matches, scores = matcher.match(features, features)
        assert matches.shape[0] == scores.shape[0]
