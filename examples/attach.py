"""safegap's IDC on the connected vehicles ("cav") of a plain SUMO scenario, in your own loop.

    python examples/attach.py [path/to/your.sumocfg]

Use ``import traci`` instead of libsumo for sumo-gui or a remote SUMO; the loop is the same.
"""

import sys
from pathlib import Path

import libsumo as traci

from safegap.sumo import PlatoonControl

cfg = (
    sys.argv[1]
    if len(sys.argv) > 1
    else str(
        Path(__file__).resolve().parents[1]
        / "python/safegap/scenarios/highway-mixed/highway-mixed.sumocfg"
    )
)
traci.start(["sumo", "-c", cfg, "--end", "120", "--collision.mingap-factor", "0"])
control = PlatoonControl(traci, vtypes=["cav"], controller="idc", network="cellular")
traci.addStepListener(control)
while traci.simulation.getMinExpectedNumber() > 0:
    traci.simulationStep()
traci.close()
result = control.result()
print({k: result.summary[k] for k in ("controlled_vehicles", "platoons", "collisions")})
result.write("results/attach-example")
