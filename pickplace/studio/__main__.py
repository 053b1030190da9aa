"""`python -m pickplace.studio [data=...] [weights=DIR] [host=127.0.0.1] [port=8765]
[studio.audit=FILE] [studio.proposals=FILE] [studio.token=T]` (configs/studio.yaml): the studio's
web app over a dataset, until Ctrl-C. `page=cell weights=DIR arm=sim|grbl|acl|uarm source=...`
adds the Cell page (the arm run from the browser, studio/cell.py); its dataset pages are there
when its dataset is.

It prints one line, `studio: <root> (<n> frames) at http://HOST:PORT/`, once it listens. Another
host than this machine's loopback needs `studio.token=` (anyone who can reach the port could
otherwise rewrite the labels). Live proposals are made for every frame in a background thread
from the start, so the review queue fills while the person works.
"""

from __future__ import annotations

import socket
import threading

from omegaconf import DictConfig

from pickplace.cli import hydra_main
from pickplace.errors import UserError

LOOPBACK = ("127.0.0.1", "localhost", "::1")
PAGES = {"frames": "/", "editor": "/editor", "review": "/review", "capture": "/capture",
         "cell": "/cell", "calibrate": "/calibrate"}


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

    from pickplace.studio.app import make_app
    from pickplace.studio.build import console_from, data_from

    host, token = str(cfg.host), cfg.studio.token
    if host not in LOOPBACK and not token:
        raise UserError(f"host={host}: another address than this machine's needs "
                        "studio.token=SECRET (anyone who reaches the port could edit the labels)")
    console = cell = None
    if cfg.page in ("cell", "calibrate"):  # one console, both pages
        from pickplace.studio.calibrate import make_calibrate_router
        from pickplace.studio.cell import Lease, make_cell_router

        console, lease = console_from(cfg), Lease(float(cfg.studio.cell.lease_s))
        cell = [make_cell_router(console, lease, float(cfg.studio.cell.fps)),
                make_calibrate_router(console, lease, dict(cfg.studio.calibrate),
                                      dict(cfg.studio.handeye))]
    data = data_from(cfg)
    sock = _listen(host, int(cfg.port))
    port = sock.getsockname()[1]
    q = f"?token={token}" if token else ""
    what = (f"{data.root} ({len(data.index)} frames)" if data is not None else "no dataset")
    if console is not None:
        what = f"cell on arm port {cfg.arm.port} ({cfg.arm.protocol}), source={cfg.source}; {what}"
    print(f"studio: {what} at http://{host}:{port}{PAGES[cfg.page]}{q}", flush=True)
    stop = threading.Event()
    if data is not None:
        threading.Thread(target=data.warm, args=(stop,), daemon=True).start()
    server = uvicorn.Server(uvicorn.Config(make_app(data, token, cell), log_level="warning",
                                           timeout_graceful_shutdown=2))
    try:
        server.run(sockets=[sock])
    finally:
        stop.set()
        if console is not None and console.abort():  # the server goes: the arm stops with it
            console.wait(10)
            print(f"studio: the cell was stopped with the server: {console.state()['fault']}")


def main() -> None:
    hydra_main("studio", run, "studio")


if __name__ == "__main__":
    main()
