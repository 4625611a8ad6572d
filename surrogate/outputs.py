"""What a surrogate models: its outputs (each in micrometres), their directions, the load drop that sets its
domain, and the races."""

OUTPUTS = ("radial_rms", "axial_rms", "l1_radial", "l1_axial", "l2_radial", "l2_axial", "l3_radial", "l3_axial")
"""Outputs, each in micrometres (columns ``<name>_um`` of a campaign table)."""


def output_direction(name: str) -> str:
    """``radial`` or ``axial``: what an output measures (``l2_radial``, ``axial_rms``; a line-resolved
    surrogate's whirl radius ``l2_forward`` is radial)."""
    return "axial" if name.endswith("axial") or name == "axial_rms" else "radial"


DIRECTION = {o: output_direction(o) for o in OUTPUTS}
LOAD = "load_drop"
"""Modelled besides the outputs: preload - smallest ball load [N], which sets the domain (loss of contact)."""
QUANTITIES = OUTPUTS + (LOAD,)
DIRECTION[LOAD] = "none"
RACES = ("outer", "inner", "ball")
"""Races a surrogate models (its document's ``race``; the outer race where a document has none)."""

