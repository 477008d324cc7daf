"""Building a SUMO scenario from plain XML files: the network with SUMO's ``netconvert``, and
a minimal ``.sumocfg`` (the scenarios that the benchmarks and tests write for themselves)."""

from __future__ import annotations

import subprocess
from collections.abc import Iterable, Mapping
from pathlib import Path

__all__ = ["build_net", "write_config"]

#: An edge of :func:`build_net`: (id, from node, to node, lanes, speed limit in m/s).
Edge = tuple[str, str, str, int, float]


def build_net(
    folder: Path,
    stem: str,
    *,
    connections: bool = False,
    nodes: Mapping[str, tuple[float, float]] | None = None,
    edges: Iterable[Edge] | None = None,
    node_types: Mapping[str, str] | None = None,
    options: Iterable[str] = (),
) -> Path:
    """Runs the ``netconvert`` of the ``eclipse-sumo`` package in ``folder`` on
    ``{stem}.nod.xml`` and ``{stem}.edg.xml`` (and ``{stem}.con.xml`` with ``connections``),
    without turnarounds, and returns the ``{stem}.net.xml`` it wrote. With ``nodes`` (id: (x,
    y), m) and ``edges`` it writes those two files first; ``node_types`` gives nodes a SUMO
    junction type (``traffic_light``, ``priority``, …; netconvert's choice otherwise);
    ``options`` are appended to netconvert's command line (``--sidewalks.guess``, …). Raises
    :class:`subprocess.CalledProcessError` (with netconvert's output) when it fails."""
    import sumo

    if nodes is not None:
        types = node_types or {}
        unknown = sorted(set(types) - set(nodes))
        if unknown:
            raise ValueError(f"node_types: {unknown} are not among the nodes")
        (folder / f"{stem}.nod.xml").write_text(
            "<nodes>"
            + "".join(
                f'<node id="{n}" x="{x:.1f}" y="{y:.1f}"'
                + (f' type="{types[n]}"' if n in types else "")
                + "/>"
                for n, (x, y) in nodes.items()
            )
            + "</nodes>"
        )
    if edges is not None:
        (folder / f"{stem}.edg.xml").write_text(
            "<edges>"
            + "".join(
                f'<edge id="{e}" from="{a}" to="{b}" numLanes="{lanes}" speed="{speed:g}"/>'
                for e, a, b, lanes, speed in edges
            )
            + "</edges>"
        )

    command = [
        str(Path(sumo.SUMO_HOME) / "bin" / "netconvert"),
        "-n",
        f"{stem}.nod.xml",
        "-e",
        f"{stem}.edg.xml",
        *(["-x", f"{stem}.con.xml"] if connections else []),
        "-o",
        f"{stem}.net.xml",
        "--no-turnarounds",
        "true",
        *options,
    ]
    subprocess.run(command, cwd=folder, check=True, capture_output=True)
    return folder / f"{stem}.net.xml"


def write_config(folder: Path, stem: str, step_length_s: float) -> Path:
    """Writes ``{stem}.sumocfg`` in ``folder``: the network ``{stem}.net.xml``, the routes
    ``{stem}.rou.xml`` and the step length; returns its path."""
    cfg = folder / f"{stem}.sumocfg"
    cfg.write_text(
        f'<configuration><input><net-file value="{stem}.net.xml"/>'
        f'<route-files value="{stem}.rou.xml"/></input>'
        f'<time><step-length value="{step_length_s}"/></time></configuration>'
    )
    return cfg
