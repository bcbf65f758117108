"""The instruments of bench/fidelity.py: MaterialX's own OSL as a Cycles script node, one measuring scene, PNG.

Three answers are compared for a document: the core evaluator, our native Blender translation and MaterialX's
generated OSL, both rendered by Cycles in the same scene with the exact-colour recipe (addon/render.py).

Bridges between the OSL MaterialX writes and a Cycles mesh (each is a source substitution, proved by rendering
texcoord, position, tangent and bitangent through both paths, see ``fidelity.py``'s instrument check):

- ``texcoord`` is OSL's parametric ``vector2(u, v)`` (``vector(u, v, 0)``), which on a Cycles mesh is the
  barycentric coordinate of the triangle, not the UV map. It is replaced by Cycles' ``geom:uv`` attribute.
- ``tangent``/``bitangent`` are ``normalize(dPdu)``/``normalize(dPdv)``: derivatives along those same parametric
  coordinates. They are replaced by the directions of increasing UV u and v (from screen-space derivatives).
- ``I`` (viewdirection) points from the surface to the viewer in Cycles' OSL, against the OSL spec: negated.
- image lookups: OSL's ``texture()`` has t = 0 at the image top, so the generator's ``fileTextureVerticalFlip``
  option is set, as any OSL host of MaterialX must; and lookups get a zero filter width (no mip blur).
- address modes and filter type: Cycles' OSL ``texture()`` ignores ``"swrap"``/``"twrap"`` and ``"interp"`` (measured
  on bpy 5.3.1: any wrap mode reads black outside [0, 1], st = 1.0 reads half the edge texel, "closest" filters
  linearly), so a tiled, clamped or scaled lookup read 0 where MaterialX's OSL means the tile or the edge. The image
  functions' lookups become ``mx_fid_texture``: MaterialX's address modes and filter applied to texel indices, each
  texel read at its centre (where Cycles' bilinear lookup is exact). See bench/fidelity_textures.py.
- colour parameters become Color sockets of the script node, which clamp at 0: they travel as vectors instead.

The measuring plane is the recipe plane with its vertices moved to (u, v, 0) and the camera framing the same UV
window, so object position equals the evaluator's modelled square (``position`` = (u, v, 0)); with one sample
per pixel every pixel sees exactly the texcoord ``RenderResult.uv_of_pixel`` names.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
from common import ROOT, load_bridge  # noqa: F401 - the benches' one loader; this folder is first on sys.path
from fidelity_textures import bridge_textures, image_sizes
from png_writer import encode_png

OSL_UV = "mx_fid_uv"  # an unused parameter fed by a UV Map node, so that Cycles exports the UV attribute
OSL_RGB = "mx_fid_rgb"
OSL_ALPHA = "mx_fid_a"
# Rendered channels of each MaterialX type: how the output appears on Emission (vector2 shows z = 0).
CHANNELS = {"float": 1, "color3": 3, "color4": 4, "vector2": 2, "vector3": 3, "vector4": 4}


class ReferenceError_(Exception):  # noqa: N818 - a message carrier, not a Python error class family
    """MaterialX could not load, generate or compile a document: the message says which step and why."""


# -- loading ------------------------------------------------------------------------------------------------------
def cycles_osl():
    """Cycles' own OSL helper module (add-on ``cycles`` in addons_core), with ``oslquery`` importable.

    Both folders ship inside the bpy wheel but are not on the module build's sys.path (shared FACTS); a bench
    script may append them, the extension itself never does.
    """
    import bpy

    local = Path(bpy.utils.resource_path("LOCAL"))
    python = "python{}.{}".format(*sys.version_info[:2])  # Blender's own Python: 3.11 in 4.5/5.0, 3.13 in 5.3
    for folder in (local / "python" / "lib" / python / "site-packages", local / "scripts" / "addons_core"):
        if str(folder) not in sys.path:
            sys.path.append(str(folder))
    import cycles.osl

    return cycles.osl


@contextlib.contextmanager
def captured_fd(fd: int = 2):
    """Collect what C code writes to a file descriptor (the OSL compiler's messages, Blender's render log)
    into ``box[0]`` instead of the terminal."""
    box = [""]
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(fd)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), fd)
        try:
            yield box
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved, fd)
            os.close(saved)
            tmp.seek(0)
            box[0] = tmp.read().decode("utf-8", "replace")


# -- MaterialX's reference ----------------------------------------------------------------------------------------
class Reference:
    """PyMaterialX's OSL for a flat document: generated, bridged to the Cycles mesh, compiled once per content."""

    def __init__(self, cache_dir: str | os.PathLike, library_root: str | os.PathLike | None = None):
        """``library_root``: a ``libraries`` folder whose definitions and genosl sources the reference uses
        (default: PyMaterialX's own). fidelity.py passes the one our core loads, so both sides read the same
        definitions; PyMaterialX's generator code stays the PyPI package's."""
        import MaterialX as mx  # noqa: N813 - MaterialX's own spelling
        from MaterialX import PyMaterialXGenOsl as gen_osl  # noqa: N813
        from MaterialX import PyMaterialXGenShader as gen_shader  # noqa: N813

        self.mx, self.gen_shader = mx, gen_shader
        self.cache = Path(cache_dir)
        self.cache.mkdir(parents=True, exist_ok=True)
        if library_root is None:
            self.search = mx.getDefaultDataSearchPath()
            self.root = Path(self.search.asString().split(os.pathsep)[0]) / "libraries"
        else:
            self.root = Path(library_root)
            self.search = mx.FileSearchPath(str(self.root.parent))
        self.stdlib = mx.createDocument()
        mx.loadLibraries([self.root.name], self.search, self.stdlib)
        self.generator = gen_osl.OslShaderGenerator.create()
        # Colour spaces (image colorspace=) and units are converted by the reference as MaterialXView does.
        cms = gen_shader.DefaultColorManagementSystem.create(self.generator.getTarget())
        cms.loadLibrary(self.stdlib)
        self.generator.setColorManagementSystem(cms)
        units = gen_shader.UnitSystem.create(self.generator.getTarget())
        registry = mx.UnitConverterRegistry.create()
        for kind in ("distance", "angle"):
            typedef = self.stdlib.getUnitTypeDef(kind)
            if typedef is not None:
                registry.addUnitConverter(typedef, mx.LinearUnitConverter.create(typedef))
        units.loadLibrary(self.stdlib)
        units.setUnitConverterRegistry(registry)
        self.generator.setUnitSystem(units)
        include = self.root / "stdlib" / "genosl" / "include"
        for header in include.glob("*.h"):
            shutil.copy(header, self.cache / header.name)
        self.compiled = 0
        self.reused = 0

    def _context(self):
        ctx = self.gen_shader.GenContext(self.generator)
        ctx.registerSourceCodeSearchPath(self.search)
        opts = ctx.getOptions()
        opts.targetColorSpaceOverride = "lin_rec709"
        opts.targetDistanceUnit = "meter"
        # OSL's texture() puts t = 0 at the top of the image (OIIO's convention, which Cycles' OSL follows) while
        # MaterialX's texcoord (0, 0) is the image's lower left: a host whose OSL texture() has t = 0 at the top
        # (Cycles in 4.5 and 5.0; 5.3 puts it at the bottom, measured) must ask for the flip.
        from mtlx_bridge.addon.blender import compat

        opts.fileTextureVerticalFlip = compat.osl_texture_origin_at_top()
        return ctx

    def load(self, text: str, folder: str | os.PathLike | None = None):
        """A PyMaterialX document from flat MaterialX text, with the standard libraries and absolute filenames."""
        mx = self.mx
        doc = mx.createDocument()
        search = mx.FileSearchPath(str(folder)) if folder else mx.FileSearchPath()
        try:
            mx.readFromXmlString(doc, text, search)
        except Exception as exc:  # PyMaterialX raises its own exception types
            raise ReferenceError_(f"PyMaterialX can't read the flattened document: {exc}") from None
        doc.setDataLibrary(self.stdlib)
        if folder:
            mx.flattenFilenames(doc, search)
        return doc

    def source(self, doc, element_path: str, bridge: bool = True, textures: bool = True) -> str:
        """The pixel-stage OSL for one output (or material node), bridged to the Cycles mesh (``textures``: also
        MaterialX's address modes and filter for image lookups, which need each image's size)."""
        element = doc.getDescendant(element_path)
        if element is None:
            raise ReferenceError_(f"PyMaterialX finds no element '{element_path}'")
        name = "mxfid_" + re.sub(r"\W", "_", element_path)
        try:
            shader = self.generator.generate(name, element, self._context())
        except Exception as exc:
            raise ReferenceError_(f"MaterialX's OSL generator fails: {exc}") from None
        src = shader.getSourceCode(self.gen_shader.PIXEL_STAGE)
        sizes = image_sizes(src) if bridge and textures else None
        return bridge_source(src, name, bridge, sizes)

    def oso(self, source: str) -> Path:
        """The compiled shader for a source, compiled at most once per content in this run's cache folder."""
        digest = hashlib.sha1(source.encode()).hexdigest()[:20]
        osl, oso = self.cache / f"s{digest}.osl", self.cache / f"s{digest}.oso"
        if oso.exists():
            self.reused += 1
            return oso
        osl.write_text(source)
        import _cycles

        with captured_fd(2) as box:
            ok = _cycles.osl_compile(str(osl), str(oso))
        if not ok or not oso.exists():
            lines = [ln for ln in box[0].splitlines() if "error" in ln.lower()] or box[0].splitlines()[-3:]
            raise ReferenceError_("OSL compile fails: " + " | ".join(ln.strip() for ln in lines[:3]))
        self.compiled += 1
        return oso


def bridge_source(src: str, shader_name: str, bridge: bool = True,
                  sizes: dict[str, tuple[int, int]] | None = None) -> str:
    """Bridge generated OSL to a Cycles mesh and expose its output as plain colour/float outputs.

    Cycles makes sockets of plain parameters only, so a struct output (vector2, vector4, color4) becomes
    ``mx_fid_rgb`` (first three channels, vector2 with z = 0) and ``mx_fid_a`` (the 4th), added to the signature.
    A closure output is left as it is. ``bridge=False`` keeps OSL's parametric coordinates (to show the need).
    ``sizes`` (image file -> width, height) bridges image lookups too (fidelity_textures); None leaves them.
    """
    if bridge:
        src = _bridge_geometry(src)
        if sizes is not None:
            src = bridge_textures(src, sizes)
    return _expose_output(_unclamped_colours(src, shader_name), shader_name)


_COLOUR_PARAM = re.compile(r"^(\s*)color (\w+) = color\(([^()]*)\)", re.M)
_COLOUR4_PARAM = re.compile(r"^(\s*)color4 (\w+) = \{color\(([^()]*)\), ([^{}]*)\}", re.M)


def _unclamped_colours(src: str, shader_name: str) -> str:
    """Colour parameters travel as vectors: Cycles makes a Color socket of each (and of the ``rgb`` field of a
    color4 struct) and Color sockets clamp their value at 0, so a negative constant would reach the shader as 0
    (measured on ``power`` with in2 < 0 and ``modulo_color4``)."""
    head = src.index(f"shader {shader_name}")
    start = src.index("\n(", head)
    end = src.index("\n)\n{", start)
    names: list[str] = []

    def as_vector(m: re.Match) -> str:
        names.append(m.group(2))
        return f"{m.group(1)}vector {m.group(2)}__fidv = vector({m.group(3)})"

    names4: list[str] = []

    def as_vector_and_float(m: re.Match) -> str:
        names4.append(m.group(2))
        pad, name = m.group(1), m.group(2)
        return f"{pad}vector {name}__fidv = vector({m.group(3)}),\n{pad}float {name}__fida = {m.group(4)}"

    signature = _COLOUR4_PARAM.sub(as_vector_and_float, _COLOUR_PARAM.sub(as_vector, src[start:end]))
    locals_ = "".join(f"    color {n} = color({n}__fidv[0], {n}__fidv[1], {n}__fidv[2]);\n" for n in names)
    locals_ += "".join(f"    color4 {n} = color4(color({n}__fidv[0], {n}__fidv[1], {n}__fidv[2]), {n}__fida);\n"
                       for n in names4)
    body = end + len("\n)\n{\n")
    return src[:start] + signature + src[end:body] + locals_ + src[body:]


# Helpers prepended to bridged sources. They are functions, not shader parameters, because MaterialX's generated
# nodegraph functions read geometry inside themselves too (gltf_normalmap's inner normalmap reads its tangent),
# where no shader parameter is in scope. "geom:uv" is Cycles' UV attribute, present because the material also
# feeds a UV Map node to the shader; tangent and bitangent are dP/du and dP/dv of that UV map, from screen-space
# derivatives (measured (1, 0, 0) and (0, 1, 0) on the plane, as Blender's UV tangent).
_HELPERS = """
vector mx_fid_uvw() { vector uv = vector(0); getattribute("geom:uv", uv); return vector(uv[0], uv[1], 0); }
vector2 mx_fid_uv2() { vector uv = mx_fid_uvw(); return vector2(uv[0], uv[1]); }
vector mx_fid_dir(int along_v)
{
    vector uv = vector(0);
    if (!getattribute("geom:uv", uv))
        return normalize(along_v ? dPdv : dPdu);
    vector a = Dx(uv), b = Dy(uv), px = Dx(P), py = Dy(P);
    float det = a[0] * b[1] - a[1] * b[0];
    vector t = along_v ? (py * a[0] - px * b[0]) : (px * b[1] - py * a[1]);
    return normalize(t / det);
}
"""


def _bridge_geometry(src: str) -> str:
    # Cycles' OSL global I points from the surface to the viewer, the opposite of the OSL spec (and of
    # MaterialX's viewdirection, camera -> surface): measured facingratio -1 on a plane facing the camera.
    src = re.sub(r"\bI\b", "(-I)", src)
    src = src.replace("vector2(u,v)", "mx_fid_uv2()").replace("vector(u,v,0)", "mx_fid_uvw()")
    src = src.replace("normalize(dPdu)", "mx_fid_dir(0)").replace("normalize(dPdv)", "mx_fid_dir(1)")
    # OSL's texture() filters over the shading point's footprint (a blurrier mip level on a small render);
    # Blender's Image Texture samples the full-resolution image. A zero-width footprint compares what MaterialX
    # defines (addressing, tiling, colour space, interpolation) instead of the two renderers' filtering.
    src = src.replace('"interp",', '"width", 0.0, "interp",')
    include = '#include "mx_funcs.h"\n'
    at = src.index(include) + len(include) if include in src else 0
    return src[:at] + _HELPERS + src[at:]


def _expose_output(src: str, shader_name: str) -> str:
    head = src.index(f"shader {shader_name}")
    paren = src.index("\n(", head) + 2
    match = re.search(r"^\s*output\s+(\w+)\s+(\w+)\s*=", src[paren:], re.M)
    if match is None:
        raise ReferenceError_("generated shader has no output parameter")
    osl_type, out = match.group(1), match.group(2)
    params = [f"    vector {OSL_UV} = vector(0)"]
    assign = ""
    if osl_type not in ("closure", "MATERIAL", "BSDF", "EDF", "VDF"):  # macros for closure color
        rgb, alpha = _channel_exprs(osl_type, out)
        params += [f"    output color {OSL_RGB} = color(0)", f"    output float {OSL_ALPHA} = 0"]
        assign = f"    {OSL_RGB} = {rgb};\n    {OSL_ALPHA} = {alpha};\n"
    src = src[:paren] + ",\n".join(params) + ",\n" + src[paren:]
    end = src.rindex("}")
    return src[:end] + assign + src[end:]


def _channel_exprs(osl_type: str, out: str) -> tuple[str, str]:
    if osl_type == "float" or osl_type == "int":
        return f"color({out})", "0"
    if osl_type == "color":
        return out, "0"
    if osl_type in ("vector", "point", "normal"):
        return f"color({out}[0], {out}[1], {out}[2])", "0"
    if osl_type == "vector2":
        return f"color({out}.x, {out}.y, 0)", "0"
    if osl_type == "vector4":
        return f"color({out}.x, {out}.y, {out}.z)", f"{out}.w"
    if osl_type == "color4":
        return f"{out}.rgb", f"{out}.a"
    raise ReferenceError_(f"output of OSL type {osl_type} can't be shown")


# -- the measuring scene ------------------------------------------------------------------------------------------
class Instrument:
    """One Cycles scene for all three answers: the UV plane (position = (u, v, 0)) or a lit sphere."""

    def __init__(self, size: int = 8, sphere_size: int = 48, sphere_samples: int = 16,
                 scratch: str | os.PathLike | None = None):
        import bpy

        self.bpy = bpy
        load_bridge()
        from mtlx_bridge.addon.tools import render as recipe

        self.recipe = recipe
        self.osl = cycles_osl()
        self.size, self.sphere_size, self.sphere_samples = size, sphere_size, sphere_samples
        self.shape = ""
        self.scene = None
        self._scratch = Path(scratch) if scratch else Path(tempfile.mkdtemp(prefix="mtlx_fid_exr_"))
        self._scratch.mkdir(parents=True, exist_ok=True)
        self._count = 0
        self.last_log = ""

    # the scene is rebuilt only when the shape changes; cases just swap the material
    def _ensure(self, shape: str, material) -> None:
        # One sample per pixel on the plane: Cycles puts the first camera sample at the pixel centre, so every
        # pixel sees exactly uv_of_pixel (measured: 3e-8 over 32x32). With the recipe's 4 samples a few pixels
        # in a thousand land up to 0.3 px off centre, which spatial graphs turn into errors above 1e-3.
        if self.shape != shape:
            size, samples = (self.size, 1) if shape == "PLANE" else (self.sphere_size, self.sphere_samples)
            self.scene = self.recipe.setup_recipe_scene(material, size=size, samples=samples, shape=shape)
            self.scene.cycles.seed = 1
            self.shape = shape
            if shape == "PLANE":
                self._uv_plane()
            else:
                self._environment()
        obj = self.scene.objects["mtlx_preview"]
        obj.material_slots[0].material = material

    def _uv_plane(self) -> None:
        """Move the recipe plane's vertices to their UVs and frame the same UV window as the recipe camera."""
        obj = self.scene.objects["mtlx_preview"]
        mesh = obj.data
        uv = mesh.uv_layers[0].data
        for loop in mesh.loops:
            u, v = uv[loop.index].uv
            mesh.vertices[loop.vertex_index].co = (u, v, 0.0)
        mesh.update()
        cam = self.scene.camera
        cam.location = (0.5, 0.5, 5.0)
        cam.data.ortho_scale = 0.5

    def _environment(self) -> None:
        """A world whose colour varies with direction (0.05..0.45 per channel), so that mirrors, glass and
        rough metals reflect something that tells their lobes apart; the recipe's sun stays the key light."""
        bpy = self.bpy
        world = bpy.data.worlds.get("mx_fid_world") or bpy.data.worlds.new("mx_fid_world")
        tree = world.node_tree if world.node_tree is not None else _world_tree(world)
        tree.nodes.clear()
        coords = tree.nodes.new("ShaderNodeTexCoord")
        ramp = tree.nodes.new("ShaderNodeVectorMath")
        ramp.operation = "MULTIPLY_ADD"
        ramp.inputs[1].default_value = (0.2, 0.2, 0.2)
        ramp.inputs[2].default_value = (0.25, 0.25, 0.25)
        background = tree.nodes.new("ShaderNodeBackground")
        out = tree.nodes.new("ShaderNodeOutputWorld")
        tree.links.new(coords.outputs["Generated"], ramp.inputs[0])
        tree.links.new(ramp.outputs["Vector"], background.inputs["Color"])
        tree.links.new(background.outputs["Background"], out.inputs["Surface"])
        self.scene.world = world

    def uv_of_pixel(self, x: int, y: int) -> tuple[float, float]:
        return self.recipe.RenderResult("", self.size, self.size, []).uv_of_pixel(x, y)

    def pixels_uv(self) -> list[tuple[int, int, float, float]]:
        return [(x, y, *self.uv_of_pixel(x, y)) for y in range(self.size) for x in range(self.size)]

    def render(self, material, shape: str = "PLANE", osl: bool = False) -> np.ndarray:
        """Render a material; the (H, W, 4) linear pixels, bottom row first."""
        self._ensure(shape, material)
        self.scene.cycles.shading_system = osl
        self._count += 1
        # Blender logs one "Saved: ..." line per render; Cycles' OSL reports runtime errors (unsupported
        # closures) on stderr: both are kept in last_log instead of the terminal.
        with captured_fd(1) as out, captured_fd(2) as err:
            result = self.recipe.render(self.scene, str(self._scratch / f"r{self._count % 4}.exr"))
        self.last_log = out[0] + err[0]
        return np.asarray(result.pixels, dtype=np.float64).reshape(result.height, result.width, 4)

    # -- materials --------------------------------------------------------------------------------------------
    def native_material(self, group, output_name: str):
        from mtlx_bridge.addon.tools.preview import group_output_material

        return group_output_material(group, output_name)

    def osl_material(self, oso: Path, closure: bool = False, alpha: bool = False):
        """A material running a compiled reference shader: its colour (or 4th channel) through Emission, or its
        closure straight into the Material Output."""
        bpy = self.bpy
        mat, emission = self.recipe.emission_material("mx_fid_osl")
        tree = mat.node_tree
        script = tree.nodes.new("ShaderNodeScript")
        script.mode = "EXTERNAL"
        script.filepath = str(oso)
        messages: list[str] = []
        with captured_fd(2):
            ok = self.osl.update_script_node(script, lambda _kind, msg: messages.append(str(msg)))
        if not ok:
            bpy.data.materials.remove(mat)
            raise ReferenceError_("Cycles refuses the compiled shader: " + "; ".join(messages))
        uvmap = tree.nodes.new("ShaderNodeUVMap")
        tree.links.new(uvmap.outputs["UV"], script.inputs[OSL_UV])
        if closure:
            closure_out = next(s for s in script.outputs if s.type == "SHADER")
            out_node = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
            tree.links.new(closure_out, out_node.inputs["Surface"])
            tree.nodes.remove(emission)
        else:
            tree.links.new(script.outputs[OSL_ALPHA if alpha else OSL_RGB], emission.inputs["Color"])
        return mat

    def snapshot(self) -> set[int]:
        """What data exists now, so ``release`` can remove exactly what a case created."""
        bpy = self.bpy
        return {d.session_uid for d in (*bpy.data.node_groups, *bpy.data.materials, *bpy.data.images)}

    def release(self, before: set[int]) -> None:
        bpy = self.bpy
        doomed = [d for d in (*bpy.data.node_groups, *bpy.data.materials, *bpy.data.images)
                  if d.session_uid not in before]
        bpy.data.batch_remove(doomed)


def _world_tree(world):
    world.use_nodes = True  # deprecated in 5.0 but still how a new world gets its tree
    return world.node_tree


# -- a PNG writer (no PIL here) ----------------------------------------------------------------------------------
def write_png(path: str | os.PathLike, rgb: np.ndarray) -> None:
    """Write an (H, W, 3) array of 0..1 floats as an 8-bit PNG, top row first."""
    data = (np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    Path(path).write_bytes(encode_png([row.tobytes() for row in data]))


# 3x5 glyphs for contact-sheet labels: each glyph is five rows of three bits.
_FONT = {
    "A": "010101111101101", "B": "110101110101110", "C": "011100100100011", "D": "110101101101110",
    "E": "111100110100111", "F": "111100110100100", "G": "011100101101011", "H": "101101111101101",
    "I": "111010010010111", "J": "001001001101010", "K": "101101110101101", "L": "100100100100111",
    "M": "101111111101101", "N": "110101101101101", "O": "010101101101010", "P": "110101110100100",
    "Q": "010101101110011", "R": "110101110101101", "S": "011100010001110", "T": "111010010010010",
    "U": "101101101101111", "V": "101101101101010", "W": "101101111111101", "X": "101101010101101",
    "Y": "101101010010010", "Z": "111001010100111", "0": "111101101101111", "1": "010110010010111",
    "2": "110001010100111", "3": "110001010001110", "4": "101101111001001", "5": "111100110001110",
    "6": "011100111101111", "7": "111001010010010", "8": "111101111101111", "9": "111101111001110",
    "_": "000000000000111", ".": "000000000000010", "-": "000000111000000", "/": "001001010100100",
    ":": "000010000010000", " ": "000000000000000", "+": "000010111010000",
}


def draw_text(canvas: np.ndarray, text: str, x: int, y: int, scale: int = 1, colour=(1.0, 1.0, 0.6)) -> None:
    """Draw upper-cased text into an (H, W, 3) top-row-first canvas at pixel (x, y), clipped at its edges."""
    height, width = canvas.shape[:2]
    for i, ch in enumerate(text.upper()):
        bits = _FONT.get(ch, _FONT["-"])
        for row in range(5):
            for col in range(3):
                if bits[row * 3 + col] == "1":
                    x0, y0 = x + (i * 4 + col) * scale, y + row * scale
                    if x0 + scale <= width and y0 + scale <= height:
                        canvas[y0:y0 + scale, x0:x0 + scale] = colour


def display(linear: np.ndarray) -> np.ndarray:
    """Linear values to display-referred 0..1 (sRGB transfer) for the contact sheet."""
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
