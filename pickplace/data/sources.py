"""Where input images come from: one file, a folder, or a YOLO dataset root; and named datasets."""

from __future__ import annotations

import sys
from pathlib import Path

from pickplace.data.yolo import IMAGE_SUFFIXES, read_data_yaml, split_images

REPO = Path(__file__).resolve().parents[2]
MADE = {"synthetic": "paper", "tray": "tray"}  # datasets made on first use, by their look
HINTS = {
    "synthetic": "run `make data` to make it",
    "partscounter": "it is read from ../shared/data/partscounter beside the repo, not shipped",
}


def resolve_root(root: str | Path, name: str = "yolo") -> Path:
    """A dataset root that exists: relative paths are tried against the working dir, then the repo.

    The built-in synthetic datasets are made on first use (`synthetic` about 6 s, `tray` about
    25 s) so a fresh clone just works.
    """
    p = Path(root).expanduser()
    for cand in [p] if p.is_absolute() else [Path.cwd() / p, REPO / p]:
        if (cand / "data.yaml").is_file():
            return cand
    if name in MADE:
        from pickplace.data.synth import build, write
        from pickplace.data.synth.settings import look_config

        target = p if p.is_absolute() else Path.cwd() / p
        print(f"data: {root} is missing; making the {name} dataset there (look={MADE[name]})",
              file=sys.stderr)
        cfg = look_config(MADE[name])
        return write(cfg, build(cfg), target)
    hint = HINTS.get(name, "point data.root= at a YOLO dataset root (a folder with data.yaml)")
    raise FileNotFoundError(f"data={name}: no dataset at {root} ({hint})")


def list_source(
    source: str | Path, split: str | None = None
) -> tuple[list[Path], Path | None, str | None]:
    """Images named by `source`: (files, YOLO root or None, split or None).

    A file is itself; a folder with `data.yaml` is a YOLO root whose `split` (default: `scenes` if
    present, else the first split it lists) is read; any other folder gives its image files.
    """
    src = Path(source).expanduser()
    if src.is_file():
        return [src], None, None
    if not src.is_dir():
        raise FileNotFoundError(f"source={source}: no such file or folder")
    if (src / "data.yaml").is_file():
        meta = read_data_yaml(src)
        splits = [k for k in ("train", "val", "test", "scenes") if isinstance(meta.get(k), str)]
        splits += [
            k
            for k, v in meta.items()
            if isinstance(v, str) and k.startswith("scene") and k not in splits
        ]
        if split is None:
            split = "scenes" if "scenes" in splits else (splits[0] if splits else "train")
        return split_images(src, split), src, split
    files = sorted(p for p in src.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise FileNotFoundError(f"source={source}: no images in this folder")
    return files, None, None


def read_names(path: str | Path) -> set[str]:
    """Image names listed one per line (a run's holdout.txt); `#` starts a comment."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"only={path}: no such list of image names")
    names = {ln.split("#")[0].strip() for ln in p.read_text().splitlines()}
    return {n for n in names if n}


def keep_only(files: list[Path], names: set[str] | None, what: str = "only") -> list[Path]:
    """The files named in `names` (by file name or stem); all of them when `names` is None."""
    if names is None:
        return files
    kept = [f for f in files if f.name in names or f.stem in names]
    if not kept:
        raise FileNotFoundError(f"{what}: none of its {len(names)} names is in the source")
    return kept


def read_each(files: list[Path], prog: str, skipped: list[str], source: str | None = None):
    """Yield (path, BGR frame) for each readable image. In a folder a bad file is reported on
    stderr, added to `skipped` and passed over; a single bad file is the user's error.

    With `source` (deploy, which must not touch its run folder for a source it cannot use), the
    skips are said only once a readable image turns up, and a folder with none is one line."""
    from pickplace.errors import UserError
    from pickplace.vision.image import read_image

    held: list[str] = []  # why each image so far could not be read, not said yet
    seen = source is None  # holding only until the first readable image, and only for deploy
    for path in files:
        try:
            bgr = read_image(path)
        except ValueError as e:
            if len(files) == 1:
                raise UserError(str(e)) from None
            skipped.append(str(path))
            held.append(str(e))
            if seen:
                print(f"{prog}: skipped {held.pop()}", file=sys.stderr)
            continue
        seen = True
        for why in held:
            print(f"{prog}: skipped {why}", file=sys.stderr)
        held = []
        yield path, bgr
    if not seen and held:
        raise UserError(f"source={source}: none of its {len(files)} images could be read "
                        f"(the first: {held[0]})")
