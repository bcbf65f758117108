"""Image lookups of MaterialX's generated OSL made to mean in Cycles what they mean in MaterialX (fidelity_lib).

Cycles' OSL ``texture()`` ignores ``"swrap"``/``"twrap"`` and ``"interp"``: measured on bpy 5.3.1, any wrap mode
reads black outside [0, 1], st = 1.0 reads half the edge texel, "closest" filters linearly. So every tiled, clamped
or scaled lookup of the reference read 0 where MaterialX means the next tile or the edge (corpus value outputs off by
up to 1.0, ``ND_tiledimage_*`` by 0.86-0.88). ``bridge_textures`` applies the address modes and the filter on texel
indices and reads each texel at its centre, where Cycles' bilinear lookup is exact (those cases: under 1e-6). Those
reads ask for "linear": Cycles 5.0 and 4.5 honour the options and otherwise filter with OpenImageIO's smart bicubic,
which is not the texel at its centre (0.246 off on the bench's checker).
Each image's size comes from Python: ``gettextureinfo(file, "resolution", ...)`` crashes Cycles' OSL (segfault).
"""

from __future__ import annotations

import os
import re

# MaterialX's image functions (stdlib/genosl/mx_image_*.osl) all look up ``texture(file.filename, st.x, st.y, ...)``
# with the same argument names; the whole call becomes one to mx_fid_texture, which applies the address modes and
# the filter on texel indices and reads each texel at its centre. Measured on bpy 5.3.1 with a 4x4 checker: at a
# texel centre Cycles' lookup returns the texel exactly, between centres it is bilinear, and outside [0, 1] it is
# black whatever "swrap"/"twrap" say. Images the run can't size (missing files, UDIM tokens) keep the plain call.
_TEXTURE_CALL = re.compile(r"texture\(file\.filename, st\.x, st\.y,(?P<rest>[^;]*?)\);", re.S)
_TEXTURE_HELPER = """
int mx_fid_texel(int i, int n, string mode)
{
    if (mode == "periodic")
        return i - n * int(floor(float(i) / n));
    if (mode == "clamp")
        return clamp(i, 0, n - 1);
    if (mode == "mirror") {
        int p = i - 2 * n * int(floor(float(i) / (2 * n)));
        return p < n ? p : 2 * n - 1 - p;
    }
    return (i < 0 || i >= n) ? -1 : i;  // "constant" (the caller returned the default outside [0, 1]): black
}
color mx_fid_texture(string file, vector2 st, string layer, string filtertype, color missing, float missingalpha,
                     string uwrap, string vwrap, string colorspace, output float alpha)
{
    vector2 size = mx_fid_size(file);
    int w = int(size.x), h = int(size.y);
    if (w == 0)  // not sized by the run (a missing file): the plain lookup
        return texture(file, st.x, st.y, "alpha", alpha, "subimage", layer, "width", 0.0, "interp", filtertype,
                       "missingcolor", missing, "missingalpha", missingalpha, "swrap", uwrap, "twrap", vwrap);
    float x = st.x * w - 0.5, y = st.y * h - 0.5;
    if (filtertype == "closest") {
        x = floor(st.x * w);
        y = floor(st.y * h);
    }
    int x0 = int(floor(x)), y0 = int(floor(y));
    float fx = x - x0, fy = y - y0;
    color sum = color(0);
    alpha = 0;
    for (int k = 0; k < 4; ++k) {
        int dx = k % 2, dy = k / 2;
        float weight = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
        int i = mx_fid_texel(x0 + dx, w, uwrap), j = mx_fid_texel(y0 + dy, h, vwrap);
        if (weight == 0 || i < 0 || j < 0)
            continue;
        float a = 1;
        color c = texture(file, (i + 0.5) / w, (j + 0.5) / h, "alpha", a, "subimage", layer, "width", 0.0,
                          "interp", "linear", "missingcolor", missing, "missingalpha", missingalpha
#if OSL_VERSION_MAJOR >= 1 && OSL_VERSION_MINOR >= 14
                          , "colorspace", colorspace
#endif
                          );
        sum += weight * c;
        alpha += weight * a;
    }
    return sum;
}
"""


def image_sizes(src: str) -> dict[str, tuple[int, int]]:
    """Width and height of every existing image file named by a string literal of a generated shader."""
    import bpy

    sizes: dict[str, tuple[int, int]] = {}
    for name in sorted(set(re.findall(r'"([^"<>]+\.(?:png|jpe?g|exr|hdr|tiff?|tga|bmp|tx))"', src, re.I))):
        if os.path.isfile(name):
            image = bpy.data.images.load(name, check_existing=False)
            try:
                sizes[name] = (int(image.size[0]), int(image.size[1]))
            finally:
                bpy.data.images.remove(image)
    return sizes


def bridge_textures(src: str, sizes: dict[str, tuple[int, int]]) -> str:
    """MaterialX's address modes and filter type for image lookups (see _TEXTURE_CALL); needs each image's size."""
    if not sizes or not _TEXTURE_CALL.search(src):
        return src

    def call(m: re.Match) -> str:
        rest = m.group("rest")
        alpha = re.search(r'"alpha", (\w+)', rest)
        missing_alpha = re.search(r'"missingalpha", (\w+)', rest)
        colorspace = "file.colorspace" if "file.colorspace" in rest else '""'
        return (f"mx_fid_texture(file.filename, st, layer, filtertype, missingColor, "
                f"{missing_alpha.group(1) if missing_alpha else '1.0'}, uaddressmode, vaddressmode, {colorspace}, "
                f"{alpha.group(1) if alpha else 'mx_fid_alpha'});")

    body = _TEXTURE_CALL.sub(call, src)
    body = re.sub(r"(\n\s*vector2 st = mx_transform_uv\(texcoord\);)", r"\1\n    float mx_fid_alpha = 0;", body)
    table = "".join(f'    if (file == "{name}")\n        return vector2({w}, {h});\n' for name, (w, h) in sizes.items())
    helpers = f"vector2 mx_fid_size(string file)\n{{\n{table}    return vector2(0, 0);\n}}\n" + _TEXTURE_HELPER
    include = '#include "mx_funcs.h"\n'
    at = body.index(include) + len(include) if include in body else 0
    return body[:at] + helpers + body[at:]
