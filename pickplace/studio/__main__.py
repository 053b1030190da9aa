"""`python -m pickplace.studio [data=...] [weights=DIR] [host=127.0.0.1] [port=8765]
[studio.audit=FILE] [studio.proposals=FILE] [studio.token=T]` (configs/studio.yaml): the studio's
web app over a dataset, until Ctrl-C.

It prints one line, `studio: <root> (<n> frames) at http://HOST:PORT/`, once it listens. Another
host than this machine's loopback needs `studio.token=` (anyone who can reach the port could
otherwise rewrite the labels). Live proposals are made for every frame in a background thread
from the start, so the review queue fills while the person works.
"""

from __future__ import annotations

import socket
import threading
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from pickplace.cli import hydra_main
from pickplace.errors import UserError

LOOPBACK = ("127.0.0.1", "localhost", "::1")
PAGES = {"frames": "/", "editor": "/editor", "review": "/review", "capture": "/capture"}


def _proposer(cfg: DictConfig):
    """weights= as predict loads it, else the extractor's blobs."""
    from pickplace.studio.proposals import export_proposals, extractor_proposals

    if cfg.weights is not None:
        from pickplace.runtime.load import predictor_from

        pred = predictor_from(OmegaConf.create({"weights": cfg.weights, "threads": cfg.threads,
                                                "detector": "auto"}), "studio")
        return export_proposals(pred)
    from pickplace.vision.extractors import make_extractor

    return extractor_proposals(make_extractor(OmegaConf.to_container(cfg.extractor, resolve=True),
                                              float(cfg.data.px_per_cm)))


def _listen(host: str, port: int) -> socket.socket:
    # IPPROTO_TCP named: asyncio sets TCP_NODELAY only on sockets that say they are TCP, and
    # without it every answer on a kept-alive connection waits ~40 ms (Nagle + delayed ACK).
    sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM,
                         socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as e:
        raise UserError(f"host={host} port={port}: cannot listen there ({e.strerror})") from None
    sock.listen(128)  # connections queue from here on: the printed address answers at once
    return sock


def run(cfg: DictConfig) -> None:
    import uvicorn

    from pickplace.data.sources import resolve_root
    from pickplace.studio.app import make_app
    from pickplace.studio.dataset import ReviewRule, StudioData
    from pickplace.studio.proposals import read_proposals

    host, token, s = str(cfg.host), cfg.studio.token, cfg.studio
    if host not in LOOPBACK and not token:
        raise UserError(f"host={host}: another address than this machine's needs "
                        "studio.token=SECRET (anyone who reaches the port could edit the labels)")
    if "root" not in cfg.data:  # data=mix: several roots
        raise UserError(f"data={cfg.data.name}: the studio serves one dataset; choose one of its "
                        "sets' data configs")
    root = resolve_root(cfg.data.root, cfg.data.name)
    try:
        fixed = read_proposals(s.proposals) if s.proposals is not None else None
        data = StudioData(root, Path(s.audit), cfg.data.exhaustive,
                          None if fixed is not None else _proposer(cfg),
                          ReviewRule(float(s.review.confidence), float(s.review.support),
                                     float(s.review.iou)), fixed)
        data.audit()  # a malformed audit file is said now, not on the first request
    except ValueError as e:
        raise UserError(str(e)) from None
    sock = _listen(host, int(cfg.port))
    port = sock.getsockname()[1]
    q = f"?token={token}" if token else ""
    print(f"studio: {root} ({len(data.index)} frames) at http://{host}:{port}"
          f"{PAGES[cfg.page]}{q}", flush=True)
    stop = threading.Event()
    threading.Thread(target=data.warm, args=(stop,), daemon=True).start()
    server = uvicorn.Server(uvicorn.Config(make_app(data, token), log_level="warning"))
    try:
        server.run(sockets=[sock])
    finally:
        stop.set()


def main() -> None:
    hydra_main("studio", run, "studio")


if __name__ == "__main__":
    main()
