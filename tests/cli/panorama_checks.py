"""What the panorama tests measure on clearroute-panorama's outputs, in plain Python: the images
(PNG, 8-bit RGB or RGBA) and panorama.glb (uncompressed, glb_write.h: glTF y-up, ENU = (x, -z, y)).

The edges of a panorama (issue: the panorama's edges): the region's border does not move, the
deformation fades out towards it instead of ramping up next to it, the images show terrain down to
their bottom edge (no sky below the region's near edge), and feature ends are not raised into
cones. A run with the visibility weights at 0 gives the rest surface to compare with (the shape
and anchor terms are stationary at the identity, so the solver stays there)."""
import json
import math
import struct
import zlib

SKY = (170, 200, 235)  # render.h ShadingOptions::sky
IDENTITY = ["--w-screen", "0", "--w-occlusion", "0", "--w-backface", "0"]


def read_png(path):
    """(width, height, rows of (r, g, b) tuples)."""
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG")
    at, idat = 8, b""
    while at < len(data):
        n, kind = struct.unpack_from(">I4s", data, at)
        body = data[at + 8:at + 8 + n]
        at += 12 + n
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack_from(">IIBB", body)
            if depth != 8 or colour not in (2, 6):
                raise ValueError(f"{path}: only 8-bit RGB(A) PNGs")
        elif kind == b"IDAT":
            idat += body
    bpp = 3 if colour == 2 else 4
    raw, stride, rows, prev, p = zlib.decompress(idat), width * bpp, [], bytearray(width * bpp), 0
    for _ in range(height):
        kind, line = raw[p], bytearray(raw[p + 1:p + 1 + stride])
        p += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if kind == 1:
                line[x] = (line[x] + a) & 255
            elif kind == 2:
                line[x] = (line[x] + b) & 255
            elif kind == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif kind == 4:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(line[x:x + 3]) for x in range(0, stride, bpp)])
        prev = line
    return width, height, rows


def sky_pixels_in_bottom_rows(png, rows):
    """Pixels of exactly the sky colour in the bottom `rows` rows."""
    _, height, image = read_png(png)
    return sum(px == SKY for row in image[height - rows:] for px in row)


def _glb(path):
    data = open(path, "rb").read()
    _, _, length = struct.unpack_from("<III", data, 0)
    at, js, binary = 12, None, None
    while at < length:
        n, kind = struct.unpack_from("<II", data, at)
        chunk = data[at + 8:at + 8 + n]
        at += 8 + n
        if kind == 0x4E4F534A:
            js = json.loads(chunk)
        elif kind == 0x004E4942:
            binary = chunk
    return js, binary


def _accessor(js, binary, index):
    a = js["accessors"][index]
    view = js["bufferViews"][a["bufferView"]]
    count = a["count"] * {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[a["type"]]
    fmt = {5126: "f", 5125: "I", 5123: "H"}[a["componentType"]]
    return struct.unpack_from(f"<{count}{fmt}", binary, view.get("byteOffset", 0) + a.get("byteOffset", 0))


def glb_terrain(path):
    """The deformed terrain's vertices, ENU metres, row-major like the region."""
    js, binary = _glb(path)
    for mesh in js["meshes"]:
        if "terrain" in mesh["name"]:
            p = _accessor(js, binary, mesh["primitives"][0]["attributes"]["POSITION"])
            return [(p[3 * k], -p[3 * k + 2], p[3 * k + 1]) for k in range(len(p) // 3)]
    raise ValueError(f"{path}: no terrain mesh")


def glb_line_ends(path, name):
    """The end points (ENU) of the polylines of the LINES node `name` (route, lift, piste, road)."""
    js, binary = _glb(path)
    for mesh in js["meshes"]:
        if mesh["name"] == name:
            prim = mesh["primitives"][0]
            p = _accessor(js, binary, prim["attributes"]["POSITION"])
            points = [(p[3 * k], -p[3 * k + 2], p[3 * k + 1]) for k in range(len(p) // 3)]
            idx = _accessor(js, binary, prim["indices"]) if "indices" in prim else range(len(points))
            uses = {}
            for k in idx:
                uses[k] = uses.get(k, 0) + 1
            return [points[k] for k, n in uses.items() if n == 1]
    return []


def border_displacements(rest, deformed, nx, ny):
    """The largest displacement (metres) at each distance 0, 1, 2, ... from the region's border."""
    out = {}
    for j in range(ny):
        for i in range(nx):
            d = min(i, j, nx - 1 - i, ny - 1 - j)
            k = j * nx + i
            out[d] = max(out.get(d, 0.0), math.dist(rest[k], deformed[k]))
    return [out[d] for d in sorted(out)]


def mean_displacement(rest, deformed):
    return sum(math.dist(a, b) for a, b in zip(rest, deformed)) / len(rest)


def steepest_near(points, nx, ny, spacing, centre, radius):
    """The steepest triangle (degrees) of the grid surface `points` with its first vertex within
    `radius` metres (a square) of `centre` (ENU; the rest position of the grid is regular)."""
    x0, y0 = points[0][0], points[0][1]
    ci, cj, r = (centre[0] - x0) / spacing, (centre[1] - y0) / spacing, radius / spacing
    worst = 0.0
    for j in range(max(0, int(cj - r)), min(ny - 1, int(cj + r) + 1)):
        for i in range(max(0, int(ci - r)), min(nx - 1, int(ci + r) + 1)):
            a, b, c = points[j * nx + i], points[j * nx + i + 1], points[(j + 1) * nx + i]
            u = [b[k] - a[k] for k in range(3)]
            v = [c[k] - a[k] for k in range(3)]
            n = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
            cos = max(-1.0, min(1.0, n[2] / math.sqrt(sum(x * x for x in n))))
            worst = max(worst, math.degrees(math.acos(cos)))
    return worst


def feature_end_changes(rest_glb, after_glb, name, nx, ny, spacing, radius=300):
    """Per end point of the `name` polylines: (slope increase within `radius` m, height change m)."""
    rest, after = glb_terrain(rest_glb), glb_terrain(after_glb)
    ends_rest, ends_after = glb_line_ends(rest_glb, name), glb_line_ends(after_glb, name)
    out = []
    for e, f in zip(ends_rest, ends_after):
        out.append((steepest_near(after, nx, ny, spacing, e, radius) - steepest_near(rest, nx, ny, spacing, e, radius),
                    f[2] - e[2]))
    return out
