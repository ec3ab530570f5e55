"""Drag laws chosen by name in the case file ([coupling].drag).

A drag law is a ``@wp.func beta(eps, r, mu, rho_f, dv)`` returning the momentum-exchange
coefficient beta (kg/(m^3 s)) of a sphere of radius r (m) in fluid of porosity eps, viscosity mu
(Pa s) and density rho_f (kg/m^3) at slip speed dv = |v_f - v_p| >= 0 (m/s); the sphere then
gets F_d = eps V beta (v_f - v_p) (:func:`laws.drag_force`). "none" is no drag (a test double).

Adding a law: write its ``@wp.func`` with that signature and SI units in its docstring, test it
against hand values (tests/couplers/test_coupling_laws.py), and register it here by "module:function"
(imported only when a case chooses it) or, from your own code, with :func:`register_drag_law`
before the case is read; the coupler builds its drag kernel with it (docs/architecture.md has a
worked example).
"""
from __future__ import annotations

import importlib

#: name -> the beta function, as "module:function" or the function itself (None: no drag)
DRAG_LAWS: dict = {
    "tsuji": "sphdem.couplers.laws:tsuji_beta",
    "di_felice": "sphdem.couplers.laws:di_felice_beta",
    "none": None,
}


def register_drag_law(name: str, beta) -> None:
    """Make ``beta`` (a ``@wp.func`` as in the module docstring, or "module:function") the drag
    law called ``name``."""
    if not name or name in DRAG_LAWS:
        raise ValueError(f"a drag law named {name!r} is already registered" if name else "a drag law needs a name")
    DRAG_LAWS[name] = beta


def drag_law(name: str):
    """The beta function registered as ``name`` (None for "none")."""
    law = DRAG_LAWS[name]
    if isinstance(law, str):
        module, func = law.split(":")
        law = getattr(importlib.import_module(module), func)
    return law


def drag_names() -> list[str]:
    """The names [coupling].drag may take."""
    return list(DRAG_LAWS)
