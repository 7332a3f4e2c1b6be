"""Issue 14's adversarial design range, shared by the sweeps: module 0.2-1.5 mm, 60-300 teeth,
Zc = Zr + 2 or + 4, tooth arcs and wall scaled by the module, w0* about the tooth-number difference."""

from __future__ import annotations

import random

from hdgear.design import default_design


def random_changes(rng: random.Random) -> dict:
    """One design's changes to the built-in design, drawn from ``rng`` (seeded by the caller: the same
    seed gives the same changes). Not validated: many draws are designs hdgear refuses."""
    m = rng.uniform(0.2, 1.5)
    z = rng.randrange(60, 301, 2)
    dz = rng.choice([2, 4])
    return dict(
        name=f"random{rng.randrange(10 ** 6)}",
        gear={"module": round(m, 4), "z_flex": z, "z_circ": z + dz},
        tooth={"ha_coef": round(rng.uniform(0.6, 0.85), 3), "hf_coef": round(rng.uniform(0.85, 1.0), 3),
               "rho_a": round(m * rng.uniform(1.3, 1.9), 4), "rho_f": round(m * rng.uniform(1.3, 1.95), 4),
               "delta_deg": round(rng.uniform(3.0, 10.0), 2), "k": round(rng.uniform(1.1, 1.9), 3)},
        flexspline={"d": round(m * rng.uniform(0.8, 1.3), 4)},
        wave={"w0_coef": round(rng.uniform(0.8, 1.25) * dz / 2, 3)},
    )


def random_design(rng: random.Random):
    """The design of :func:`random_changes`; raises ``DesignError`` where validation refuses it."""
    return default_design().with_changes(**random_changes(rng))


def random_design_file(rng: random.Random, path) -> None:
    """Write the design of :func:`random_changes` as a design file, valid or not (what a user may write)."""
    import tomllib

    from hdgear.tomlwrite import dumps
    data = tomllib.loads(default_design().to_toml())
    for key, value in random_changes(rng).items():
        if isinstance(value, dict):
            data.setdefault(key, {}).update(value)
        else:
            data[key] = value
    with open(path, "w", encoding="utf-8") as f:
        f.write(dumps(data))
