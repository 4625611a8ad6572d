"""What a surrogate models: its outputs (each in micrometres), their directions, the load drop that sets its
domain, and the races."""

OUTPUTS = ("radial_rms", "axial_rms", "l1_radial", "l1_axial", "l2_radial", "l2_axial", "l3_radial", "l3_axial")
"""Outputs, each in micrometres (columns ``<name>_um`` of a campaign table)."""
DIRECTION = {o: ("axial" if o.endswith("axial") or o == "axial_rms" else "radial") for o in OUTPUTS}
LOAD = "load_drop"
"""Modelled besides the outputs: preload - smallest ball load [N], which sets the domain (loss of contact)."""
QUANTITIES = OUTPUTS + (LOAD,)
DIRECTION[LOAD] = "none"
RACES = ("outer", "inner", "ball")
"""Races a surrogate models (its document's ``race``; the outer race where a document has none)."""
