"""rths's own blocks, registered by name."""

from . import ats, controllers, lead_pi, plants, sensors, silva2020, substructures

BUILTIN = {kind: dict(mod.BLOCKS) for kind, mod in (("controller", controllers), ("plant", plants),
                                                    ("sensor", sensors), ("substructure", substructures))}
BUILTIN["plant"].update(silva2020.BLOCKS)
BUILTIN["controller"].update(ats.BLOCKS)
BUILTIN["controller"].update(lead_pi.BLOCKS)
