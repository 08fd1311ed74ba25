"""``wheelsim bench NAME``: performance benchmarks (they print figures; they are not tests).

Each benchmark is ``benchmarks/perf/bench_<NAME>.py`` exposing ``main(argv: list[str]) -> int``.
"""

from __future__ import annotations

import importlib
import pkgutil

from core.errors import WheelsimError


def available() -> list[str]:
    import benchmarks.perf as pkg

    return sorted(m.name[len("bench_"):] for m in pkgutil.iter_modules(pkg.__path__) if m.name.startswith("bench_"))


def register(sub) -> None:
    p = sub.add_parser("bench", help="run a performance benchmark and print its figures",
                       description="Run a performance benchmark: " + ", ".join(available()))
    p.add_argument("name", help="benchmark name: " + ", ".join(available()))
    p.add_argument("rest", nargs="*", help="arguments passed to the benchmark (put them after --)")
    p.set_defaults(func=run)


def run(args) -> int:
    names = available()
    if args.name not in names:
        raise WheelsimError(f"bench: unknown benchmark {args.name!r}; expected one of {', '.join(names)}")
    module = importlib.import_module(f"benchmarks.perf.bench_{args.name}")
    return int(module.main(list(args.rest)) or 0)
