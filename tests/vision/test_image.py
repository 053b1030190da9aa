import cv2
import numpy as np
import pytest

from pickplace.vision.image import as_bgr8, read_image


def test_gray_is_replicated():
    g = np.array([[0, 7], [128, 255]], np.uint8)
    out = as_bgr8(g)
    assert out.shape == (2, 2, 3) and out.dtype == np.uint8
    assert (out[:, :, 0] == g).all() and (out[:, :, 1] == g).all() and (out[:, :, 2] == g).all()
    assert (as_bgr8(g[:, :, None]) == out).all()


def test_bgra_is_composited_on_white():
    px = np.array([[[10, 20, 30, 0], [10, 20, 30, 255], [0, 0, 0, 128]]], np.uint8)
    out = as_bgr8(px)
    assert out[0, 0].tolist() == [255, 255, 255]  # fully transparent -> the white sheet
    assert out[0, 1].tolist() == [10, 20, 30]  # opaque -> the colour itself
    assert out[0, 2].tolist() == [127, 127, 127]  # 255 * (1 - 128/255) = 127 exactly


def test_dtype_scaling():
    u16 = np.array([[0, 128, 129, 257, 65535]], np.uint16)
    # x * 255/65535: 0.498 -> 0, 0.502 -> 1, exactly 1, 255
    assert as_bgr8(u16)[0, :, 0].tolist() == [0, 0, 1, 1, 255]
    f = np.array([[0.0, 0.2, 0.5, 1.0, 1.7]])
    assert as_bgr8(f)[0, :, 0].tolist() == [0, 51, 128, 255, 255]  # 127.5 rounds up; clipped
    b = np.array([[True, False]])
    assert as_bgr8(b)[0, :, 0].tolist() == [255, 0]


@pytest.mark.parametrize("bad, words", [
    (np.zeros((0, 4), np.uint8), "empty"),
    (np.zeros((2, 2, 2, 2, 2), np.uint8), "shape"),
    (np.zeros((4, 4, 2), np.uint8), "shape"),
    (np.zeros((4, 4), np.int32), "dtype int32"),
    (np.full((2, 2), np.nan), "NaN"),
])
def test_bad_input_names_the_culprit(bad, words):
    with pytest.raises(ValueError, match=f"frame7: .*{words}"):
        as_bgr8(bad, name="frame7")


def test_read_real_files(tmp_path):
    gray = np.arange(12, dtype=np.uint8).reshape(3, 4) * 20
    cv2.imwrite(str(tmp_path / "g.png"), gray)
    assert (read_image(tmp_path / "g.png")[:, :, 1] == gray).all()

    bgra = np.zeros((2, 2, 4), np.uint8)
    bgra[0, 0] = (200, 100, 50, 255)
    cv2.imwrite(str(tmp_path / "a.png"), bgra)
    out = read_image(tmp_path / "a.png")
    assert out[0, 0].tolist() == [200, 100, 50] and out[1, 1].tolist() == [255, 255, 255]

    deep = np.array([[0, 257 * 3, 65535]], np.uint16)
    cv2.imwrite(str(tmp_path / "d.png"), deep)
    assert read_image(tmp_path / "d.png")[0, :, 0].tolist() == [0, 3, 255]


def test_unreadable_files_raise_with_the_path(tmp_path):
    (tmp_path / "empty.png").write_bytes(b"")
    (tmp_path / "junk.jpg").write_bytes(b"this is not an image at all" * 10)
    noise = np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    ok, jpg = cv2.imencode(".jpg", noise)
    assert ok
    raw = jpg.tobytes()
    (tmp_path / "cut.jpg").write_bytes(raw[: len(raw) // 2])  # cut inside the scan data
    (tmp_path / "head.jpg").write_bytes(raw[:100])  # cut inside the header
    for name, why in [("empty.png", "empty file"), ("junk.jpg", "corrupt"),
                      ("cut.jpg", "truncated"), ("head.jpg", "corrupt"),
                      ("missing.png", "No such file")]:
        with pytest.raises(ValueError, match=f"{name}: cannot decode image.*{why}"):
            read_image(tmp_path / name)
    # The untruncated JPEG itself is fine.
    (tmp_path / "whole.jpg").write_bytes(raw)
    assert read_image(tmp_path / "whole.jpg").shape == (64, 64, 3)


def test_write_image_writes_whole_pictures_or_none(tmp_path):
    from pickplace.vision.image import write_image

    img = np.random.default_rng(0).integers(0, 255, (12, 9, 3), dtype=np.uint8)
    p = write_image(tmp_path / "sub" / "a.png", img)
    assert np.array_equal(cv2.imread(str(p)), img)
    with pytest.raises(ValueError, match="cannot encode"):
        write_image(tmp_path / "b.notanimage", img)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["sub"]  # no temp file left behind
