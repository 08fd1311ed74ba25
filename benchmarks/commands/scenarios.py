"""``wheelsim scenarios``: list or validate scenario catalogues."""

from __future__ import annotations

from scenarios.model import catalogue_path, load_catalogue


def register(sub) -> None:
    p = sub.add_parser("scenarios", help="list or validate a scenario catalogue (table1, negatives or a YAML path)")
    p.add_argument("catalogue", nargs="?", default="table1", help="catalogue name or YAML file")
    p.add_argument("--validate", action="store_true", help="only validate (exit 2 with the error if invalid)")
    p.set_defaults(func=run)


def run(args) -> int:
    scenarios = load_catalogue(catalogue_path(args.catalogue))
    if args.validate:
        print(f"{catalogue_path(args.catalogue)}: {len(scenarios)} scenarios, valid")
        return 0
    for s in scenarios:
        vp = s.viewpoint
        print(f"{s.id:34s} {s.structure.kind:9s} offset {vp.offset_angle_deg:5.1f} deg  distance {vp.distance_m:4.1f} m  "
              f"{s.condition:16s} frames {s.frames}")
    return 0
