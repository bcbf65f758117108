"""Upgrade documents written for older MaterialX versions to 1.39, as MaterialX's ``Document::upgradeVersion`` does.

``upgrade_document(doc)`` edits a document read by ``mtlx_core.read`` in place and returns one INFO ``Issue``
(code ``upgrade``) per change, naming the element changed; new elements carry the source line of the element
they came from. A document already at 1.39 (or without a version, which MaterialX reads as current, or newer) is
left untouched. Steps run in version order, each over the whole document, as MaterialX runs them; a 1.36
document goes 1.36 -> 1.37 -> 1.38 -> 1.39, a 1.22 one through every step from 1.22 (1.26 is followed by 1.34).

Generated names follow MaterialX (``swizzle``, ``swizzle2``, ``separate``, ``<node>__layer_top``...), so an
upgraded document has the nodes, types, names and connections PyMaterialX produces when it reads the same file
(the tests check this against ``materialx`` 1.39.5). Deliberate differences, all marked in the rules:

* New nodes sit next to the node they feed or replace (MaterialX appends most at the end of their graph), and
  comments inside a replaced element move with it. Order carries no meaning in MaterialX.
* A 1.36 ``<backdrop>`` has its ``<parameter>`` children made attributes; MaterialX's rule for this never fires.
* ``subsurface_bsdf``: the radius input's ``output=`` goes with its other binding (MaterialX leaves it dangling).
* Inputs with both a value and a connection lose the value (MaterialX after 1.39.5; 1.39.5 keeps both).
* ``channels`` on a nodegraph's own input: the swizzle goes where that input's connection is resolved, around the
  graph (MaterialX puts it inside, where the node it reads is out of reach); ``channels`` read through an
  interface input holding a value use that input's type (MaterialX guesses one from the channel letters).
* A legacy ``<shaderref>`` whose nodedef is not in the document is looked up in ``library`` (the standard
  libraries by default); MaterialX then falls back to a ``surfaceshader`` of the ``node=`` category, or to a node
  without a category. With ``library=Library()`` the lookup stays inside the document, as in MaterialX.
* Versions MaterialX has no step from (1.27 to 1.33, before 1.22, nonsense) are left as they are, with a warning;
  MaterialX leaves them alone silently.

Rules (old -> new); "step" is the version a rule upgrades from. The steps before 1.36 are in
``upgrade_rules_legacy.py``, 1.36 and 1.37 in ``upgrade_rules.py``, 1.38 in ``upgrade_rules_139.py``:

=====  ====================================================  =====================================================
step   older syntax                                          newer syntax
=====  ====================================================  =====================================================
1.22   any ``type="vector"``                                 ``vector3``
1.23   ``<shader shadername=...>``                           ``node=...``
1.23   ``<assign>`` (document level)                         ``<materialassign>``
1.24   ``<input graphname=...>``                             ``opgraph=...``
1.25   ``<constant>`` parameter ``color``                    ``value``
1.26   ``<opgraph>``                                         ``<nodegraph>``
1.26   ``<shader shadertype= shaderprogram=>``               ``<nodedef type="surfaceshader" node=...>`` (removed
                                                             again at 1.36, as a legacy shader nodedef)
1.26   ``<shaderref shadertype=...>``                        ``type="surfaceshader"``
1.26   ``<parameter type="opgraphnode" value="N">`` on a     ``<input nodename="N">`` typed as N (else color3); on
       node / on an output                                   an output ``in``: the output's ``nodename=``
1.26   a shaderref named like a nodedef                      ``nodedef=`` and ``node=`` set from it
1.26   nodedef input ``opgraph=`` ``graphoutput=``           a ``<bindinput nodegraph= output=>`` on its
                                                             shaderrefs; the attributes removed
1.26   ``<geomattr>``; ``udim`` geomprops                    ``<geomprop>``; a ``geominfo1`` with a ``udimset``
1.34   ``type="matrix"``; ``default=`` (no ``value=``)       ``matrix44``; ``value=``
1.34   ``<materialassign name="M">``                         ``material="M"``
1.35   geomname value ``*``                                  ``/``
1.35   filename ``%UDIM``, ``%UVTILE``                       ``<UDIM>``, ``<UVTILE>`` (an absent value becomes
                                                             ``value=""``, as in MaterialX)
1.35   ``<material>`` / ``<override name="P">``              a ``<bindinput>`` on its shaderrefs for the nodedef
                                                             input whose ``publicname`` is P
1.35   ``<materialinherit material=>``,                      ``inherit=`` on the material / look
       ``<lookinherit look=>``
1.36   ``<nodedef type="T">`` (``defaultinput=``)            ``<output name="out" type="T">`` (``defaultinput=`` on
                                                             it); ``multioutput``: no output added
1.36   ``<nodedef shadertype=...>`` (legacy shader def)      removed; shaderrefs naming it drop ``nodedef=``
1.36   ``<geominfo>`` / ``<geomattr>``                       ``<geomprop>``
1.36   ``<geomattrvalue attrname=...>``                      ``<geompropvalue geomprop=...>``
1.36   ``<invert type="matrix33|matrix44">``                 ``<invertmatrix>``
1.36   ``<rotate>``                                          ``<rotate2d>`` (vector2) or ``<rotate3d>``
1.36   ``<compare>`` intest, cutoff, in1, in2                ``<ifgreatereq>`` value1, value2 (an input), in2, in1
1.36   ``<transformpoint|vector|normal>`` without            ``<transformmatrix>``
       fromspace/tospace
1.36   ``<combine>``                                         ``<combine2|3|4>`` (by in3/in4 present)
1.36   ``<separate>``                                        ``<separate2|3|4>`` (by the type of ``in``)
1.36   ``<backdrop>`` with ``<parameter>`` children          attributes ``contains``, ``width``, ``height``, ...
1.37   any ``type="color2"``                                 ``vector2``; on a node's ports, ``channels`` and
                                                             ``output`` downstream and its ``channels`` value map
                                                             r -> x, a -> y
1.37   ``<material>`` / ``<shaderref node= nodedef=>``,      a shader node per shaderref (category and type from
       ``<bindinput>``, ``<bindparam>``, ``<bindtoken>``     its nodedef; ``nodedef``/``target``/``version`` kept)
                                                             with ``<input>``s / ``<token>``s, and a
                                                             ``surfacematerial`` node named as the material, one
                                                             input per shader type; material attributes kept
1.37   ``<material>`` without shaderrefs                     removed (a warning)
1.37   ``dielectric_brdf``, ``generalized_schlick_brdf``,    ``*_bsdf``; a connected ``base`` input becomes a
       ``sheen_brdf``, ``thin_film_brdf``                    ``layer`` node (top: the BSDF, renamed
                                                             ``<name>__layer_top``) that takes the BSDF's name
1.37   ``dielectric_btdf`` (``interior``)                    ``dielectric_bsdf`` with ``scatter_mode="T"``
1.37   ``conductor_brdf`` reflectivity, edge_color           ``conductor_bsdf`` ior, extinction from a new
                                                             ``artistic_ior`` ``<name>__artistic_ior``
1.37   ``diffuse_brdf``, ``burley_diffuse_brdf``,            ``oren_nayar_diffuse_bsdf``, ``burley_diffuse_bsdf``,
       ``diffuse_btdf``, ``subsurface_brdf``                 ``translucent_bsdf``, ``subsurface_bsdf``
1.37   ``artistic_ior`` outputs ior/extinction (vector3)     color3; a vector3 input reading them gets a
                                                             ``convert`` ``<node>__convert_<output>``
1.37   ``atan2`` in1, in2                                    in2, in1 (1.38 order; renamed again in 1.38)
1.37   ``rotate3d`` ``<parameter name="axis">``              ``<input>``
1.37   a node in a top-level nodegraph named like an         renamed ``<name>2`` (connections follow); a
       interface name an input/output/token reads            nodegraph's ``version=`` removed
1.37   ``<parameter>`` (nodes, nodedefs, graphs)             ``<input>``; on nodedefs ``uniform="true"``
1.38   ``channels="..."`` on a port                          a ``swizzle`` node (named ``swizzle``, ``swizzle2``..)
                                                             between the port and its source, then as below;
                                                             float to float: attribute dropped
1.38   value beside a connection on a node input             value removed
1.38   ``swizzle`` from a constant, or to constant           ``constant`` (``value`` the picked channels,
       channels only (``0``/``1``)                           ``0.000000``/``1.000000`` for constant channels)
1.38   ``swizzle`` to one channel                            ``extract`` with ``index``
1.38   ``swizzle`` rgb/rgba/xyz/xyzw/rr/rrr/xx/xxx           ``convert``
       (a type change only)
1.38   ``swizzle`` from float                                ``combineN`` of the input (or 0/1)
1.38   other ``swizzle``                                     ``separateN`` ``separate`` feeding ``combineN``
1.38   swizzle ``nodedef=``                                  ``ND_constant_T``, ``ND_extract_S``,
                                                             ``ND_convert_S_T``, ``ND_combineN_T``
1.38   ``layer`` with a ``thin_film_bsdf`` top               removed with the thin film; dielectric/conductor/
                                                             generalized_schlick BSDFs upstream (not
                                                             ``scatter_mode="T"``) get ``thinfilm_thickness``,
                                                             ``thinfilm_ior``; readers of the layer read the base
1.38   ``subsurface_bsdf`` radius vector3                    color3 through a ``convert`` node
1.38   ``switch`` constant which >= 5                        which 0 (it fell back to in1 with five inputs)
1.38   ``atan2`` in1, in2                                    iny, inx
1.38   ``normalmap`` ``space="object"``                      ``normalize(in * 2 - 1)``: ``multiply``,
                                                             ``subtract``, the node becomes ``normalize``
                                                             (``ND_normalize_vector3``)
1.38   ``normalmap`` ``space`` (tangent)                     input removed; normal or tangent given without
                                                             bitangent: bitangent = ``normalize(cross(N, T))``
                                                             (``normalmap_cross``, ``normalmap_cross_norm``)
1.38   ``nodedef="ND_normalmap"``                            ``ND_normalmap_float``
all    ``<materialx version="1.xx">``                        ``version="1.39"``
=====  ====================================================  =====================================================
"""

from __future__ import annotations

import re

from .errors import Issue, Severity
from .library import Library
from .model import Document
from .upgrade_edit import CODE, Editor
from .upgrade_rules import upgrade_136, upgrade_137
from .upgrade_rules_139 import upgrade_138
from .upgrade_rules_legacy import (
    upgrade_122,
    upgrade_123,
    upgrade_124,
    upgrade_125,
    upgrade_126,
    upgrade_134,
    upgrade_135,
)

CURRENT_VERSION = (1, 39)
# minor version -> (the step's rules, the minor version it leads to); 1.26 was followed by 1.34.
_STEPS = {22: (upgrade_122, 23), 23: (upgrade_123, 24), 24: (upgrade_124, 25), 25: (upgrade_125, 26),
          26: (upgrade_126, 34), 34: (upgrade_134, 35), 35: (upgrade_135, 36), 36: (upgrade_136, 37),
          37: (upgrade_137, 38), 38: (upgrade_138, 39)}
_LEADING_INT = re.compile(r"\s*([+-]?\d+)")


def document_version(doc: Document) -> tuple[int, int]:
    """The version a document declares, read as MaterialX reads it: none is current, nonsense is (0, 0)."""
    text = doc.attrs.get("version")
    if text is None:
        return CURRENT_VERSION
    parts = [p for p in text.split(".") if p]
    numbers = [_LEADING_INT.match(p) for p in parts]
    if not parts or len(parts) > 2 or not all(numbers):
        return (0, 0)
    major = int(numbers[0].group(1))  # type: ignore[union-attr]
    return (major, int(numbers[1].group(1)) if len(parts) == 2 else 0)  # type: ignore[union-attr]


def upgrade_document(doc: Document, library: Library | None = None) -> list[Issue]:
    """Upgrade ``doc`` in place to MaterialX 1.39 and return one INFO issue per change.

    ``library`` resolves legacy shaderrefs whose nodedef the document doesn't hold (default: the standard
    libraries, loaded only when needed). Included documents are not touched: each is its own file.
    """
    version = document_version(doc)
    if version >= CURRENT_VERSION:
        return []
    original = doc.attrs.get("version", "")
    if version == (0, 0):
        return [Issue(Severity.WARNING, f"version '{original}' is not a MaterialX version; the document was not "
                      "upgraded", doc.filename, doc.line, None, CODE)]
    if version[0] != 1 or version[1] not in _STEPS:
        return [Issue(Severity.WARNING, f"MaterialX has no upgrade from version {original} (1.22 to 1.26 and "
                      "1.34 to 1.38 have one); the document was left as it is", doc.filename, doc.line, None,
                      CODE)]
    ed = Editor(doc, library)
    minor = version[1]
    while minor in _STEPS:
        ed.step = f"1.{minor}"
        rules, minor = _STEPS[minor]
        rules(ed)
    doc.set("version", "1.39")
    ed.step = ""
    ed.issues.append(Issue(Severity.INFO, f"version {original} became 1.39", doc.filename, doc.line, None, CODE))
    return ed.issues
