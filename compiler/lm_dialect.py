"""The LM dialect's vocabulary, shared by the writer (:mod:`lmobj.targets.lm`) and the reader, checker
and interpreter (:mod:`lmobj.runtime.lm_syntax`, :mod:`.lm_check`, :mod:`.lm_exec`); docs/lm.md is its
reference.

Types: ``ENTIER``, ``REEL`` (an ENTIER is accepted where a REEL is expected), ``BOOLEEN``, ``VECTEUR``,
``REPERE`` (a frame: the rigid transform from it to STATION), ``TRANSFORMATION`` (a rigid displacement),
``OBJET 'name'`` (the REPERE of the solid ``name`` of the cell: binding it binds the solid), ``TABLEAU
[1..n] DE t``; and, for arguments only, ``CHAINE`` (a quoted string) and ``QUATERNION`` (``QUAT(…)``).

The contact functions follow one sign rule (thesis §4.3.1, ``fcorf``): each takes an *axis* (``VX``,
``VY``, ``VZ``, a sensor number, or a ``VECT``) and a signed threshold ``seuil``; the motion goes along
the axis when ``seuil < 0`` and against it when ``seuil > 0`` — a contact met moving along ``+u`` pushes
back along ``−u``, so its reading on ``u`` is negative. :func:`seek_direction` is that rule.
"""

from __future__ import annotations

import numpy as np

#: what the functions without an ``eps`` or moment argument use: the thesis's values (§4.3.1, §2.4.2),
#: those the compiler gives the IR
from .contact import EPS, MOMENT  # noqa: F401 - part of the dialect's vocabulary

#: sensor numbers (thesis §4.3.1: 0 = Fx, 1 = Fy, 2 = Fz) and the state variables that read them
SENSORS = ("FX", "FY", "FZ", "MX", "MY", "MZ")

NUM, REAL, BOOL, VEC, FRAME, TRSF, STR, QUAT = "ENTIER", "REEL", "BOOLEEN", "VECTEUR", "REPERE", \
    "TRANSFORMATION", "CHAINE", "QUATERNION"
TAB_INT, TAB_REAL, TAB_VEC = "TABLEAU DE ENTIER", "TABLEAU DE REEL", "TABLEAU DE VECTEUR"
MOVE = "REPERE|TRANSFORMATION"  # dplgarde's goal: a frame to go to, or a displacement
TABLES = (NUM, TAB_INT, TAB_REAL, TAB_VEC)  # n, tabcapt, tabseuil, tabvap (§4.3.1)

#: thesis (§4.3.1, Annexe C) or added (docs/lm.md); name -> (parameter types, result type)
FUNCTIONS: dict[str, tuple[tuple[str, ...], str]] = {
    "vect": ((REAL, REAL, REAL), VEC),
    "quat": ((REAL, REAL, REAL, REAL), QUAT),
    "repere": ((VEC, QUAT), FRAME),
    "translat": ((VEC, REAL), TRSF),
    "rot": ((VEC, REAL), TRSF),
    "inverse": ((FRAME + "|" + TRSF,), TRSF),
    "norme": ((VEC,), REAL),
    "direction": ((FRAME, VEC), VEC),
    "vrfrel": ((STR, FRAME, VEC, VEC, STR, FRAME, VEC, VEC, REAL, REAL), BOOL),
    "fcorf": ((FRAME, NUM, VEC, REAL, REAL, REAL), NUM),
    "fcorfv": ((FRAME, NUM, VEC, REAL, REAL, REAL) + TABLES, NUM),
    "ctcptpl": ((NUM, REAL, REAL) + TABLES, NUM),
    "ctctdrpl": ((TRSF, REAL, REAL, NUM) + TABLES, NUM),
    "ctctplpl": ((TRSF, NUM, REAL, REAL) + TABLES, NUM),
    "drteplv": ((TRSF, NUM, VEC, REAL, REAL, NUM) + TABLES, NUM),
    "contactv": ((TRSF, NUM, VEC, REAL, REAL) + TABLES, NUM),
    "fcorr": ((FRAME, NUM, REAL, REAL, REAL) + TABLES, NUM),
    "dplgarde": ((FRAME, MOVE, NUM, TAB_INT, TAB_REAL), NUM),
    "effort": ((FRAME, VEC, NUM, TAB_INT, TAB_REAL, REAL), NUM),
    "sprctct": ((VEC, REAL) + TABLES, NUM),
    "armer": ((NUM, TAB_INT, TAB_REAL), NUM),
    "plans": ((VEC, NUM, TAB_VEC, NUM, TAB_VEC), NUM),
}
# drteplIJ: translate along I, turn about J (§4.3.1); contactK: translate along K, turn about the others
IRS = {1: ("x", "y"), 2: ("x", "z"), 3: ("y", "x"), 4: ("y", "z"), 5: ("z", "x"), 6: ("z", "y")}
IROT = {f"{i}{j}": k for k, (i, j) in IRS.items()}  # "xy" -> 1
for _ij in IROT:
    FUNCTIONS[f"drtepl{_ij}"] = ((TRSF, REAL, REAL), NUM)
for _k in "xyz":
    FUNCTIONS[f"contact{_k}"] = ((TRSF, REAL, REAL), NUM)
#: the functions that make a contact (their failure sets ``iret`` to 0 instead of stopping the program)
CONTACT_FUNCTIONS = frozenset(f for f in FUNCTIONS if f.startswith(("fcor", "ctc", "drtepl", "contact", "sprctct",
                                                                    "effort")))
#: ``armer(n, tabcapt, tabseuil)`` arms n guards (GARDE) for the next motion function, which returns 2 when
#: one of them stops it (docs/lm.md)
#: ``plans(VECT(n), k, tabnrm, m, tabbloq)`` gives the next contact function the planes of its contact and
#: of its k kept contacts and the m rotations these forbid (docs/lm.md)
#: the functions that move the robot (a statement of their own in the run's report)
MOTION_FUNCTIONS = CONTACT_FUNCTIONS | {"dplgarde"}

#: predefined names: the tool frame, the world frame, the sensor readings, the axes, the constants
PREDEFINED: dict[str, str] = {"robot": FRAME, "station": FRAME, "vx": VEC, "vy": VEC, "vz": VEC, "vrai": BOOL,
                              "faux": BOOL, "identite": TRSF, **{s.lower(): REAL for s in SENSORS}}
#: VRFREL's entity kinds -> (IR kind, real)
ENTITY_KINDS = {"sommet": ("point", True), "point": ("point", False), "arete": ("line", True),
                "droite": ("line", False), "axe": ("axis", False), "face": ("plane", True),
                "plan": ("plane", False), "repere": ("frame", False)}
#: words the writer never uses as identifiers
KEYWORDS = frozenset({"programme", "monde", "var", "debut", "fin", "si", "alors", "sinon", "finsi", "tantque",
                      "faire", "finfaire", "et", "ou", "non", "deplacer", "a", "de", "via", "lier", "delier", "par",
                      "vitesse", "mode", "libre", "cartesien", "ouvrir", "fermer", "echec", "sauver", "charger",
                      "historique", "entier", "reel", "booleen", "vecteur", "repere", "transformation", "objet",
                      "tableau"}) | frozenset(PREDEFINED) | frozenset(FUNCTIONS)


def seek_direction(axis, threshold: float) -> np.ndarray:
    """The motion of a directed contact function: along the unit ``axis`` when ``threshold < 0``, against
    it when ``threshold > 0`` (the module's sign rule)."""
    v = np.asarray(axis, float)
    return -np.sign(threshold) * v / float(np.linalg.norm(v))


def axis_of(direction, threshold: float) -> np.ndarray:
    """The axis to write for a contact sought along ``direction`` with ``threshold``: the inverse of
    :func:`seek_direction`."""
    return -np.sign(threshold) * np.asarray(direction, float)
