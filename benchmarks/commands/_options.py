"""Command-line options shared by the experiment commands (not a sub-command: the name starts with _)."""


def add_backend_arguments(p) -> None:
    """``--backend local|ray`` and ``--address`` (the runner's execution backend)."""
    p.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="where tasks run: a local process pool (default) or a Ray cluster")
    p.add_argument("--address", default=None, metavar="auto|HOST:PORT",
                   help="with --backend ray: join this cluster (default: start a local one)")
