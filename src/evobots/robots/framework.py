"""Seed 001's creature as the coursework framework writes it: its URDF text and its motors.

Seed 001 (``001_e0ca6cfaada6d886.txt``, 4.1-4.2) runs its creatures through the public
coursework framework (modules ``genome``, ``creature``, ``simulation``). ``compat`` mode on
PyBullet hands PyBullet exactly what the framework hands it, so this module reproduces, from
the DNA alone and without the framework's code:

- :func:`framework_urdf`: the text of ``Creature.to_xml()`` for a DNA under a gene spec:
  the same links (every one a cylinder of the decoded length and radius, mass ``π r² l``,
  inertia 0.03 written with the framework's ``iyx`` typo), joints (always ``revolute``,
  limits written swapped), names (``str(gene) + str(len(exp_links))``; where those repeat,
  which PyBullet refuses to load, our unique names instead),
  order, number formatting (Python's ``str`` of the decoded floats) and minidom's pretty
  printing, character for character;
- :class:`FrameworkMotors`: ``Motor.get_output`` for every joint, with the framework's own
  floating-point steps (``phase = (phase + freq) % 2π``, then 1/-1 or ``np.sin``), so the
  targets are the framework's bit for bit.

The decoding itself is :func:`evobots.robots.creature_dna.decode_dna` and
:func:`~evobots.robots.creature_dna.expand_links` (the same links, frames and motor order as the
framework; only the names differ, ours being unique). The framework has no cap on links; a
body over ``max_links`` keeps the cap here too (it would take PyBullet minutes to load).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from xml.dom.minidom import Document, Element, getDOMImplementation

import numpy as np

from ..sim.framework_motors import FrameworkMotors
from .creature_dna import ExpandedLink, FlatLink, decode_dna, expand_links, repair_dna

#: The framework's robot name (``robot_tag.setAttribute("name", "pepe")``).
ROBOT_NAME = "pepe"


@dataclass(frozen=True)
class FrameworkBody:
    """A DNA as the framework builds it: its URDF text, the links in the framework's order
    with the framework's names, and one motor per joint (joint ``j`` drives link ``j + 1``)."""

    urdf: str
    names: tuple[str, ...]
    links: tuple[ExpandedLink, ...]
    flat: tuple[FlatLink, ...]
    total_links: int
    duplicate_names: bool

    @property
    def motors(self) -> FrameworkMotors:
        lks = [self.flat[e.gene] for e in self.links[1:]]
        return FrameworkMotors(pulse=tuple(lk.waveform <= 0.5 for lk in lks),
                               freq=tuple(lk.freq for lk in lks))


def framework_names(links: Sequence[ExpandedLink]) -> tuple[str, ...]:
    """The framework's link names: the root ``"0"``, every copy ``str(gene)`` followed by
    its index in the expanded list (``c.name + str(len(exp_links))`` before the append)."""
    return tuple("0" if i == 0 else f"{e.gene}{i}" for i, e in enumerate(links))


def framework_body(dna: np.ndarray | Sequence[Sequence[float]],
                   scales: np.ndarray | None = None, max_links: int = 64) -> FrameworkBody:
    """The framework's body for ``dna`` decoded with ``scales`` (a gene spec)."""
    genes, _ = repair_dna(dna, "clip")
    flat = decode_dna(genes, scales)
    links, total = expand_links(flat, max_links)
    names = framework_names(links)
    duplicate = len(set(names)) != len(names)
    if duplicate:
        # PyBullet refuses a URDF whose link names repeat ("Link name is not unique"), so
        # the framework cannot run this body at all; ours unique names keep it runnable
        # (names change nothing else: the links, joints and their order stay the same).
        names = tuple(e.name for e in links)
    return FrameworkBody(urdf=_to_xml(flat, links, names), names=names, links=tuple(links),
                         flat=tuple(flat), total_links=total, duplicate_names=duplicate)


def framework_urdf(dna: np.ndarray | Sequence[Sequence[float]],
                   scales: np.ndarray | None = None, max_links: int = 64) -> str:
    """The framework's ``Creature.to_xml()`` for ``dna``."""
    return framework_body(dna, scales, max_links).urdf


# ----------------------------------------------------------------------------- the text
def _el(doc: Document, tag: str, **attrs: str) -> Element:
    e = doc.createElement(tag)
    for k, v in attrs.items():
        e.setAttribute(k.rstrip("_"), v)
    return e


def _cylinder(doc: Document, lk: FlatLink, wrapper: str) -> Element:
    w = _el(doc, wrapper)
    g = _el(doc, "geometry")
    g.appendChild(_el(doc, "cylinder", length=str(lk.length), radius=str(lk.radius)))
    w.appendChild(g)
    return w


def _link(doc: Document, lk: FlatLink, name: str) -> Element:
    tag = _el(doc, "link", name=name)
    inertial = _el(doc, "inertial")
    # The framework's mass: pi r^2 * height, with its operand order (bit for bit).
    mass = np.pi * (lk.radius * lk.radius) * lk.length
    inertial.appendChild(_el(doc, "mass", value=str(mass)))
    # ``iyx`` for ``iyz`` is the framework's own typo; PyBullet ignores the inertia anyway
    # unless told to use the file's (URDF_USE_INERTIA_FROM_FILE), which it is not.
    inertial.appendChild(_el(doc, "inertia", ixx="0.03", iyy="0.03", izz="0.03", ixy="0",
                             ixz="0", iyx="0"))
    tag.appendChild(_cylinder(doc, lk, "visual"))
    tag.appendChild(_cylinder(doc, lk, "collision"))
    tag.appendChild(inertial)
    return tag


def _axis(gene: float) -> str:
    # The framework's three separate ifs; a value fits exactly one of them.
    if gene <= 0.33:
        return "1 0 0"
    if gene <= 0.66:
        return "0 1 0"
    return "0 0 1"


def _joint(doc: Document, lk: FlatLink, e: ExpandedLink, name: str, parent: str) -> Element:
    tag = _el(doc, "joint", name=f"{name}_to_{parent}", type="revolute")
    tag.appendChild(_el(doc, "parent", link=parent))
    tag.appendChild(_el(doc, "child", link=name))
    tag.appendChild(_el(doc, "axis", xyz=_axis(lk.axis)))
    tag.appendChild(_el(doc, "limit", effort="1", upper="-3.1415", lower="3.1415",
                        velocity="1"))
    rpy1 = lk.rpy[0] * e.sibling
    x = lk.xyz
    tag.appendChild(_el(doc, "origin", rpy=f"{rpy1} {lk.rpy[1]} {lk.rpy[2]}",
                        xyz=f"{x[0]} {x[1]} {x[2]}"))
    return tag


def _to_xml(flat: Sequence[FlatLink], links: Sequence[ExpandedLink],
            names: Sequence[str]) -> str:
    impl = getDOMImplementation()
    assert impl is not None
    doc = impl.createDocument(None, "start", None)
    robot = doc.createElement("robot")
    for e, name in zip(links, names, strict=True):
        robot.appendChild(_link(doc, flat[e.gene], name))
    for e, name in zip(links[1:], names[1:], strict=True):
        assert e.parent is not None
        robot.appendChild(_joint(doc, flat[e.gene], e, name, names[e.parent]))
    robot.setAttribute("name", ROBOT_NAME)
    return '<?xml version="1.0"?>' + robot.toprettyxml()
