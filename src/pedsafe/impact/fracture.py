"""Bone sites that fracture as one: pairs of capped bending springs capped on their resultant.

A long-bone site bends about two hinges (x, y), each a capped joint spring (a position actuator
with a force range, :func:`pedsafe.pedestrian.model.fracture_pairs`). Capped per axis, an
oblique bend would carry up to sqrt(2) times the fracture moment; the contact callback caps
each pair on its resultant instead (:func:`resultant_cap_controls`, the same in ``contact.c``).
Equations: ``docs/equations/contact.md`` (C6).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from ..errors import InputError

__all__ = ["parse_bone_pairs", "bone_actuator_ids", "resultant_cap_controls"]


def parse_bone_pairs(pairs) -> tuple[tuple[str, str], ...]:
    """The pairs ``(x, y)`` of actuator names, checked (``bone_pairs`` of the contact)."""
    out = []
    for p in pairs:
        if not (isinstance(p, tuple | list) and len(p) == 2
                and all(isinstance(n, str) and n for n in p)):
            raise InputError("bone_pairs", p, "pairs (x, y) of actuator names")
        out.append((p[0], p[1]))
    return tuple(out)


def bone_actuator_ids(model: mujoco.MjModel, pairs: Sequence[tuple[str, str]]) -> np.ndarray:
    """Actuator ids of the pairs in ``model``, (n, 2) floats (as written into userdata)."""
    ids = np.zeros((len(pairs), 2))
    for i, pair in enumerate(pairs):
        for k, name in enumerate(pair):
            a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if a < 0:
                raise InputError("bone_pairs", name, "actuator names of the model")
            ids[i, k] = a
    return ids


def resultant_cap_controls(model, data, ids: np.ndarray) -> np.ndarray:
    """Controls that cap each pair of capped joint springs on their resultant (N m or N).

    A capped spring is a position actuator: force ``f = gain ctrl + b0 + b1 q`` clipped to its
    force range ``+-cap`` (``b1 = -gain = -k``). For a pair (x, y) with equal caps, the elastic
    forces ``e = b0 + b1 q`` form a vector; when ``|e| > cap`` the pair should carry
    ``cap e / |e|`` (the failure moment in the direction of bending) instead of each axis
    clipped alone, which lets an oblique bend carry up to sqrt(2) cap. So the control is
    ``ctrl = (cap / |e| - 1) e / gain`` (``0`` while elastic); the result is inside each force
    range, so the clip does not act. Equations: docs/equations/contact.md (C6).

    Parameters
    ----------
    ids : (n, 2) int array
        Actuator ids of the pairs.

    Returns
    -------
    (n, 2) ndarray
        ``ctrl`` of each actuator.
    """
    ids = np.asarray(ids, dtype=int).reshape(-1, 2)
    q = data.qpos[model.jnt_qposadr[model.actuator_trnid[ids, 0]]]
    e = model.actuator_biasprm[ids, 0] + model.actuator_biasprm[ids, 1] * q
    cap = model.actuator_forcerange[ids[:, 0], 1]
    r = np.hypot(e[:, 0], e[:, 1])
    over = r > cap
    scale = np.where(over, cap / np.where(over, r, 1.0) - 1.0, 0.0)
    return scale[:, None] * e / model.actuator_gainprm[ids, 0]

