"""``rcast gui``: the local web front end (:mod:`rcast_jax.gui`)."""
from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("gui", help="serve the local web front end")
    p.add_argument("--port", type=int, default=8765, help="TCP port (0 picks a free one)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default: this machine only)")
    p.add_argument("--runs-dir", default=None, help="where past runs are kept (default ~/.rcast/gui_runs)")
    p.set_defaults(func=run)


def run(args) -> int:
    from rcast_jax.gui.server import serve
    return serve(host=args.host, port=args.port, runs_dir=args.runs_dir)
