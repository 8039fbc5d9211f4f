"""``rths records``: the ground-motion records that ship with rths (``record: {builtin: NAME}``).

For each built-in record: dt, points, duration, PGA (m/s^2 and g), all computed from the shipped
data, and the source from the manifest (``rths/data/ground_motions/records.json``).
"""

from __future__ import annotations

from typing import Annotated

import typer


def record_rows() -> list:
    """[{name, dt_s, points, duration_s, pga_m_s2, pga_g, source, description, sha256}] of the
    built-in records, measured on the data (not copied from the manifest)."""
    from ..ground_motions import BUILTIN_RECORDS, G, builtin_digest, builtin_manifest, builtin_record

    rows = []
    for name in BUILTIN_RECORDS:
        gm = builtin_record(name)
        entry = builtin_manifest()[name]
        rows.append({"name": name, "dt_s": gm.dt, "points": len(gm), "duration_s": gm.duration_s,
                     "pga_m_s2": gm.pga, "pga_g": gm.pga / G, "source": entry["source"],
                     "description": entry["description"], "sha256": builtin_digest(name)})
    return rows


def register(app: typer.Typer) -> None:
    """Add ``records`` to a typer app."""

    @app.command("records")
    def records(
        as_json: Annotated[bool, typer.Option("--json", help="print the table as JSON")] = False,
    ):
        """List the built-in ground-motion records (use one as `record: {builtin: NAME}`)."""
        rows = record_rows()
        if as_json:
            import json

            typer.echo(json.dumps(rows, indent=2))
            return
        from rich.console import Console
        from rich.markup import escape
        from rich.table import Table

        from ..ground_motions import builtin_catalog

        table = Table(title="built-in records (a config names one as record: {builtin: NAME})")
        for col in ("NAME", "dt [s]", "points", "duration [s]", "PGA [m/s^2]", "PGA [g]", "source"):
            table.add_column(escape(col), no_wrap=col != "source",
                             justify="right" if "[" in col or col == "points" else "left")
        for r in rows:
            table.add_row(r["name"], f"{r['dt_s']:g}", str(r["points"]), f"{r['duration_s']:.2f}",
                          f"{r['pga_m_s2']:.4f}", f"{r['pga_g']:.4f}", r["source"])
        console = Console(highlight=False)
        if not console.is_terminal:
            console = Console(highlight=False, width=max(console.width, 200))
        console.print(table)
        cat = builtin_catalog()
        console.print(f"{cat['description']}. Reference: {cat['reference']}. Data: {cat['format']}; "
                      f"time in {cat['units']['time']}, acceleration in {cat['units']['acceleration']}.",
                      markup=False)
