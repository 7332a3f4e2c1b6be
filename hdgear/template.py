"""The commented design file that ``hdgear init`` writes: every key, its meaning, unit and default."""

from __future__ import annotations

from .design import Design, schema
from .tomlwrite import format_value

__all__ = ["design_template"]


def design_template(design: Design, name: str | None = None, origin: str | None = None) -> str:
    """TOML text with every key of every table, commented; derived keys are shown commented out
    with the value hdgear derives for this design, so uncommenting one overrides it.

    ``origin`` names the file the starting values came from (None: the paper's design)."""
    resolved = design.resolved_values()
    lines = [
        "# hdgear design file. Every key is listed; lines starting with '#' are comments.",
        "# Keys commented out are derived from the others: the value shown is what hdgear",
        "# derives for this design; uncomment a line to override it.",
        ("# Starting values: the paper's design (Wei et al. 2025, Table 1)." if origin is None
         else f"# Starting values: the design in {origin}."),
        "",
        f"name = {format_value(name or design.name)}    # output folder name under outputs/",
    ]
    for section, doc, flds in schema():
        lines += ["", f"[{section}]    # {doc}"]
        obj = getattr(design, section)
        for f in flds:
            value = getattr(obj, f.name)
            unit = f.metadata["unit"]
            meaning = f.metadata["doc"] + (f", {unit}" if unit else "")
            choices = f.metadata.get("choices")
            if choices:
                many = str(f.type).startswith("tuple")
                meaning += (" (any of " if many else " (one of ") + ", ".join(repr(c) for c in choices) + ")"
            if value is None:
                derived = resolved.get(section, {}).get(f.name)
                if derived is None:         # a key of another tooth form or wave generator
                    lines.append(f"# {f.name} =    # {meaning}; not used by this design")
                else:
                    lines.append(f"# {f.name} = {_short(derived)}    # {meaning}; derived")
            else:
                lines.append(f"{f.name} = {format_value(value)}    # {meaning}")
    return "\n".join(lines) + "\n"


def _short(value) -> str:
    """A derived value for display: floats to 10 significant digits (no binary noise)."""
    if isinstance(value, float):
        return format_value(float(f"{value:.10g}"))
    return format_value(value)
