"""Input sources and named dataset roots."""

import cv2
import numpy as np
import pytest

from pickplace.data.sources import list_source, resolve_root


def _img(p):
    cv2.imwrite(str(p), np.zeros((4, 4, 3), np.uint8))
    return p


def test_file_folder_and_yolo_root(tmp_path):
    f = _img(tmp_path / "a.png")
    assert list_source(f) == ([f], None, None)
    d = tmp_path / "folder"
    d.mkdir()
    b, a = _img(d / "b.jpg"), _img(d / "a.JPG")
    (d / "notes.txt").write_text("x")
    assert list_source(d)[0] == [a, b]
    root = tmp_path / "ds"
    for split in ("train", "scenes"):
        (root / "images" / split).mkdir(parents=True)
        _img(root / "images" / split / f"{split}.jpg")
    (root / "data.yaml").write_text(
        "train: images/train\nscenes: images/scenes\nnames: [CAP, RES]\n"
    )
    files, r, split = list_source(root)
    assert (r, split, [p.name for p in files]) == (root, "scenes", ["scenes.jpg"])
    assert [p.name for p in list_source(root, "train")[0]] == ["train.jpg"]


def test_missing_and_empty_sources_say_so(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such file"):
        list_source(tmp_path / "nope")
    with pytest.raises(FileNotFoundError, match="no images"):
        list_source(tmp_path)
    with pytest.raises(FileNotFoundError, match="data=partscounter: no dataset at .*not shipped"):
        resolve_root(tmp_path / "absent", "partscounter")
