"""``rcast gui``: the local web front end (placeholder until rcast_jax.gui lands)."""
from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("gui", help="serve the local web front end")
    p.add_argument("--port", type=int, default=8765)
    p.add_argument("--host", default="127.0.0.1")
    p.set_defaults(func=run)


def run(args) -> int:
    from rcast_jax.gui.server import serve
    return serve(host=args.host, port=args.port)
