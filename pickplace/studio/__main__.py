"""`python -m pickplace.studio [data=...] [host=127.0.0.1] [port=8765] [studio.audit=FILE]
[studio.token=T]` (configs/studio.yaml): the studio's web app over a dataset, until Ctrl-C.

It prints one line, `studio: <root> (<n> frames) at http://HOST:PORT/`, once it listens. Another
host than this machine's loopback needs `studio.token=` (anyone who can reach the port could
otherwise rewrite the labels).
"""

from __future__ import annotations

import socket
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from pickplace.cli import hydra_main
from pickplace.errors import UserError
from pickplace.schema.given import say

LOOPBACK = ("127.0.0.1", "localhost", "::1")


def run(cfg: DictConfig) -> None:
    import uvicorn

    from pickplace.data.sources import resolve_root
    from pickplace.studio.app import make_app
    from pickplace.studio.dataset import StudioData, extractor_proposals
    from pickplace.vision.extractors import make_extractor

    host, token = str(cfg.host), cfg.studio.token
    if host not in LOOPBACK and not token:
        raise UserError(f"host={host}: another address than this machine's needs "
                        "studio.token=SECRET (anyone who reaches the port could edit the labels)")
    if cfg.weights is not None:  # said, not dropped in silence (issue 20's rule)
        say("studio", [f"weights={cfg.weights} has no effect yet: the proposals come from "
                       f"extractor={cfg.extractor.name}"])
    root = resolve_root(cfg.data.root, cfg.data.name)
    ex = make_extractor(OmegaConf.to_container(cfg.extractor, resolve=True),
                        float(cfg.data.px_per_cm))
    try:
        data = StudioData(root, Path(cfg.studio.audit), cfg.data.get("exhaustive", "all"),
                          extractor_proposals(ex))
        data.audit()  # a malformed audit file is said now, not on the first request
    except ValueError as e:
        raise UserError(str(e)) from None
    sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, int(cfg.port)))
    except OSError as e:
        raise UserError(f"host={host} port={cfg.port}: cannot listen there "
                        f"({e.strerror})") from None
    sock.listen(128)  # connections queue from here on: the printed address answers at once
    port = sock.getsockname()[1]
    q = f"?token={token}" if token else ""
    print(f"studio: {root} ({len(data.index)} frames) at http://{host}:{port}/{q}", flush=True)
    server = uvicorn.Server(uvicorn.Config(make_app(data, token), log_level="warning"))
    server.run(sockets=[sock])


def main() -> None:
    hydra_main("studio", run, "studio")


if __name__ == "__main__":
    main()
