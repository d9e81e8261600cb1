"""`hwm catalog`: the index of a folder of recordings (a campaign's), listed and filtered."""

from __future__ import annotations

import argparse
import csv
import sys
import textwrap
from pathlib import Path
from typing import Any

from rig.cli.support import print_json
from rig.user_input import CommandError, number_type


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "catalog",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=textwrap.fill(
            "List the recordings of a folder (a campaign's --out) with their steady holds, "
            "from DIR/catalog.sqlite: made when missing, brought up to date with the folder's "
            "files whenever it is opened, rebuilt from them when damaged or written by a newer "
            "hwm-rig. The recordings stay the truth (docs/campaigns.md).",
            79,
        ),
    )
    p.add_argument("folder", metavar="DIR")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--rebuild", action="store_true", help="remake every row from the files")
    what.add_argument(
        "--add",
        nargs="+",
        metavar="FILE",
        help="index recordings made outside a campaign (they must be in DIR: the catalog is "
        "rebuilt from DIR's files)",
    )
    p.add_argument("--dampers", metavar="XRYL", help="only this configuration, e.g. 2R2L")
    p.add_argument(
        "--theta-d",
        type=number_type(above=0.0, maximum=90.0),
        metavar="DEG",
        help="only runs at this θD",
    )
    p.add_argument(
        "--rpm",
        type=number_type(minimum=0.0),
        metavar="N",
        help="only holds at this speed (within 2 %%, at least 5 rpm)",
    )
    p.add_argument(
        "--counted", action="store_true", help="only counted runs (complete, not set aside)"
    )
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="a JSON list of runs, each with its holds")
    out.add_argument("--csv", action="store_true", help="CSV, one row per hold")
    p.set_defaults(handler=run)


def _note(text: str) -> None:
    print(f"hwm catalog: note: {text}", file=sys.stderr)


def _configuration(text: str | None) -> str | None:
    if text is None:
        return None
    from sim import ParameterError, canonical_configuration

    try:
        return canonical_configuration(text)
    except ParameterError as error:
        raise CommandError(f"--dampers {text}: {error}") from None


def _added(folder: Path, files: list[str]) -> list[Path]:
    from recordings import Recording, RecordingFormatError

    paths = []
    for name in files:
        path = Path(name)
        if not path.is_file():
            raise CommandError(f"--add {name}: no such file")
        if path.resolve().parent != folder.resolve():
            raise CommandError(
                f"--add {name}: not in {folder}; copy or move it there first (the catalog is "
                "rebuilt from the folder's files, so it indexes only what the folder holds)"
            )
        if path.suffix != ".h5":
            raise CommandError(f"--add {name}: not an HDF5 recording (.h5)")
        try:
            Recording.open(path, salvage=True).close()
        except (OSError, RecordingFormatError, ValueError, KeyError) as error:
            raise CommandError(f"--add {name}: {' '.join(str(error).split())}") from None
        paths.append(path.resolve().parent / path.name)
    return paths


RUN_FIELDS = ("file", "campaign", "run_name", "dampers", "theta_d_deg", "counted", "set_aside")


def _number(value: Any, digits: int = 2) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def _text(runs: list[dict[str, Any]]) -> str:
    if not runs:
        return "no recording matches"
    lines = [
        f"{'run':24} {'conf.':6} {'θD':>5} {'rpm':>6} {'x meas/model mm':>16} "
        f"{'y meas/model mm':>16} {'E meas/model J':>15}  file"
    ]
    for r in runs:
        theta = "" if r["theta_d_deg"] is None else f"{r['theta_d_deg']:g}"
        state = "" if r["counted"] else f"  ({r['set_aside'] or 'incomplete'}, not counted)"
        if r["problem"]:
            state += f"  [{r['problem']}]"
        head = f"{r['run_name'][:24]:24} {r['dampers'] or '—':6} {theta:>5}"
        if not r["holds"]:
            lines.append(
                f"{head} {'—':>6} {'no steady hold':>16} {'':16} {'':15}  {r['file']}{state}"
            )
        for h in r["holds"]:
            x = f"{_number(h['amplitude_x_measured_mm'])}/{_number(h['amplitude_x_model_mm'])}"
            y = f"{_number(h['amplitude_y_measured_mm'])}/{_number(h['amplitude_y_model_mm'])}"
            e = f"{_number(h['energy_per_rev_measured_j'])}/{_number(h['energy_per_rev_model_j'])}"
            lines.append(
                f"{head} {h['speed_rpm']:6.0f} {x:>16} {y:>16} {e:>15}  {r['file']}{state}"
            )
    return "\n".join(lines)


def _csv(runs: list[dict[str, Any]]) -> None:
    from rig.campaign.catalog_rows import HOLD_FIGURES  # loaded by the catalog's query already

    hold_fields = ("speed_rpm", *HOLD_FIGURES)
    cells = sorted({c["channel"] for r in runs for h in r["holds"] for c in h["cells"]})
    header = [*RUN_FIELDS, "hold", *hold_fields]
    for channel in cells:
        header += [f"{channel}_measured_n", f"{channel}_model_n"]
    # The drift figures of each hold (a fitted model's runs): the mean residual and the change
    # the test decided on, as the recording's drift table names them.
    figures = sorted({f for r in runs for h in r["holds"] for f in h.get("drift", {})})
    for figure in figures:
        header += [f"{figure}.mean_pct", f"{figure}.shift_pct"]
    writer = csv.writer(sys.stdout, lineterminator="\n")
    writer.writerow(header)
    for r in runs:
        base = [r[k] for k in RUN_FIELDS]
        for h in r["holds"] or [None]:
            if h is None:
                writer.writerow(base)
                continue
            by_channel = {c["channel"]: c for c in h["cells"]}
            row = [*base, h["hold"], *(h[k] for k in hold_fields)]
            for channel in cells:
                c = by_channel.get(channel)
                row += [c["amplitude_measured_n"], c["amplitude_model_n"]] if c else ["", ""]
            drift = h.get("drift", {})
            for figure in figures:
                d = drift.get(figure)
                row += [d["mean_pct"], d["shift_pct"]] if d else ["", ""]
            writer.writerow(["" if v is None else v for v in row])


def run(args: argparse.Namespace) -> int:
    from rig.campaign.catalog import Catalog, CatalogError, Query
    from rig.campaign.folder import foreign_files

    folder = Path(args.folder)
    if not folder.is_dir():
        raise CommandError(f"{folder}: no such folder")
    odd = foreign_files(folder)
    if odd:
        raise CommandError(
            f"{folder}: holds files that are not recordings ({', '.join(odd[:3])}"
            f"{'…' if len(odd) > 3 else ''}); a catalog folder holds recordings, catalog.sqlite "
            "and report.md only"
        )
    catalog = Catalog(folder, notify=_note)
    query = Query(
        dampers=_configuration(args.dampers),
        theta_d_deg=args.theta_d,
        rpm=args.rpm,
        counted_only=args.counted,
    )
    try:
        if args.rebuild:
            names = catalog.rebuild()
            _note(f"rebuilt from {len(names)} recordings")
        elif args.add:
            names = catalog.add(_added(folder, args.add))
            _note(f"indexed {', '.join(names)}")
        else:
            catalog.sync()
        runs = catalog.runs(query)
    except CatalogError as error:
        raise CommandError(str(error)) from None
    if args.json:
        print_json(runs)
    elif args.csv:
        _csv(runs)
    else:
        print(_text(runs))
    return 0
