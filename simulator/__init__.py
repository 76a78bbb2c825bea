"""GearWatch physics: the seed paper's 6-DOF helical gear pair with wear.

Knows nothing of HTTP, SQL or plotting (see docs/architecture.md).
"""

from simulator.params import Gearbox, load_gearbox, reference_gearbox

__all__ = ["Gearbox", "load_gearbox", "reference_gearbox"]
