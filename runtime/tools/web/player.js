// clearroute web player: plays a drive written by clearroute-drive --export-web (the files:
// schemas/web-drive.md of the clearroute sources). Each view is drawn the way the library's GL
// renderer draws it (runtime/src/gl/gl_renderer.cpp), with its own shader programs (shaders/):
//   1. terrain into an RGBA8UI colour target and an R32UI target holding the depth's float bits;
//   2. lines (roads through the field, the route placed as the drive placed it) and the car into a
//      second RGBA8UI target, tested against those depth bits;
//   3. both composited onto the canvas.
// The route's visible fraction is measured on the depth bits read back, as clearroute's metric
// measures it (measureRouteVisibility, visibility.h); in the perspective view the hidden part of the
// route is drawn dashed on an overlay. Frames and units: the tileset ENU frame, metres, z up;
// screen pixels x right, y down. window.player is the page's API (the test uses it too).
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';

const $ = (id) => document.getElementById(id);

async function fetchOk(url, as) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
  return response[as]();
}

// ---- drive.bin -------------------------------------------------------------------------------

// A little-endian reader over drive.bin.
class Reader {
  constructor(buffer, offset) { this.view = new DataView(buffer); this.at = offset; }
  f64(n) { const a = []; for (let i = 0; i < n; i++, this.at += 8) a.push(this.view.getFloat64(this.at, true)); return a; }
  f32(n) { const a = []; for (let i = 0; i < n; i++, this.at += 4) a.push(this.view.getFloat32(this.at, true)); return a; }
  u32() { const v = this.view.getUint32(this.at, true); this.at += 4; return v; }
  bytes(n) { const b = new Uint8Array(this.view.buffer, this.at, n); this.at += n; return b; }
  align(k) { this.at = Math.ceil(this.at / k) * k; }
}

function readRoute(buffer, drive) {
  const n = drive.route.points, r = new Reader(buffer, drive.route.offset);
  const points = [], distance = new Float64Array(n);
  for (let k = 0; k < n; k++) {
    const [e, north, u, d] = r.f64(4);
    points.push([e, north, u]);
    distance[k] = d;
  }
  return { points, distance, tunnel: r.bytes(n).slice() };
}

// One frame's record (drive_web.cpp, WebExport::addFrame). The field stays packed until used.
function readFrame(buffer, offset) {
  const r = new Reader(buffer, offset);
  const [timeS, distanceM, e, n, u, headingRad] = r.f64(6);
  const f = { timeS, distanceM, car: [e, n, u], headingRad, view: r.f64(16), projection: r.f64(16) };
  f.uniforms = { eyeHigh: r.f32(3), eyeLow: r.f32(3), viewRotation: r.f32(9), viewOffset: r.f32(3), projection: r.f32(16) };
  f.carWedge = r.f32(6);
  const tileCount = r.u32();
  f.tiles = [];
  for (let k = 0; k < tileCount; k++) f.tiles.push(r.u32());
  const nx = r.u32(), ny = r.u32();
  const [ox, oy, step, planeHeight, , , lo, hi] = r.f32(8);
  const packed = r.bytes(r.u32());
  f.field = nx >= 2 && ny >= 2 ? { nx, ny, origin: [ox, oy], step, planeHeight, lo, hi, packed } : null;
  r.align(4);
  const first = r.u32(), count = r.u32();
  f.placed = { first, xyz: r.f32(3 * count) };
  return f;
}

// The field's samples: zlib-inflated byte planes of per-row differences, dequantised as
// QuantisedField::value does in float32.
async function unpackField(field) {
  const stream = new Blob([field.packed]).stream().pipeThrough(new DecompressionStream('deflate'));
  const planes = new Uint8Array(await new Response(stream).arrayBuffer());
  const n = field.nx * field.ny, values = new Float32Array(n);
  const f = Math.fround, scale = f(f(field.hi - field.lo) / 65535);
  let q = 0;
  for (let k = 0; k < n; k++) {
    if (k % field.nx === 0) q = 0;
    q = (q + (planes[k] | (planes[n + k] << 8))) & 0xffff;
    values[k] = f(field.lo + f(q * scale));
  }
  return values;
}

// ---- the route and its visibility (visibility.h) ---------------------------------------------

// The route's points as a view draws it: the occlusion-free view's placed run replaced.
function routePoints(route, frame, deformed) {
  if (!deformed || frame.placed.xyz.length === 0) return route.points;
  const points = route.points.slice();
  for (let k = 0; k < frame.placed.xyz.length / 3; k++)
    points[frame.placed.first + k] = frame.placed.xyz.slice(3 * k, 3 * k + 3);
  return points;
}

// routeSlice (drive_scene.h): the points from `from` to `to` metres along the route.
function routeSlice(route, points, from, to) {
  const out = [];
  for (let k = 0; k < points.length; k++) if (route.distance[k] >= from && route.distance[k] <= to) out.push(points[k]);
  return out.length >= 2 ? out : [];
}

function transform(m, x, y, z) {  // column-major 4 x 4 times (x, y, z, 1)
  return [m[0] * x + m[4] * y + m[8] * z + m[12], m[1] * x + m[5] * y + m[9] * z + m[13],
          m[2] * x + m[6] * y + m[10] * z + m[14], m[3] * x + m[7] * y + m[11] * z + m[15]];
}

// measureRouteVisibility (route_visibility.cpp) on the depth read back (window depth in [0, 1],
// rows from the top): samples every sampleSpacingM up to lookAheadM ahead; a sample counts when
// it is on screen, in front and not in a tunnel, and is visible when its depth, pulled the draped
// bias towards the eye, is not behind the terrain's there.
function measureVisibility(route, points, frame, depth, width, height, options) {
  const P = frame.projection;
  const depthAt = (x, y) => depth[y * width + x];
  const terrainDepthAt = (x, y) => {  // terrainDepthAt (render.h): bilinear between pixel centres
    const fx = Math.min(Math.max(x - 0.5, 0), width - 1), fy = Math.min(Math.max(y - 0.5, 0), height - 1);
    const x0 = Math.floor(fx), y0 = Math.floor(fy), x1 = Math.min(x0 + 1, width - 1), y1 = Math.min(y0 + 1, height - 1);
    const ax = fx - x0, ay = fy - y0;
    const top = depthAt(x0, y0) + ax * (depthAt(x1, y0) - depthAt(x0, y0));
    const bottom = depthAt(x0, y1) + ax * (depthAt(x1, y1) - depthAt(x0, y1));
    return Math.fround(top + ay * (bottom - top));
  };
  const eyeDepth = (x, y) => {  // metres; NaN for an empty pixel
    const d01 = depthAt(x, y);
    if (!(d01 < 1)) return NaN;
    const ndc = 2 * d01 - 1, den = ndc * P[11] - P[10];
    return Math.abs(den) > 0 ? -(P[14] - ndc * P[15]) / den : NaN;
  };
  const slopeM = (x, y) => {  // terrainDepthSlopeM (render.h)
    const px = Math.floor(x), py = Math.floor(y), centre = eyeDepth(px, py);
    if (!Number.isFinite(centre)) return 0;
    let slope = 0;
    for (const [dx, dy] of [[1, 0], [0, 1]]) {
      let best = Infinity;
      for (const s of [-1, 1]) {
        const i = px + s * dx, j = py + s * dy;
        if (i < 0 || j < 0 || i >= width || j >= height) continue;
        const z = eyeDepth(i, j);
        if (Number.isFinite(z)) best = Math.min(best, Math.abs(z - centre));
      }
      if (Number.isFinite(best)) slope = Math.max(slope, best);
    }
    return slope;
  };
  const affine = P[3] === 0 && P[7] === 0 && P[11] === 0 && P[15] === 1;
  const biasedDepth = (p, bias) => {  // biasedDepth01: eye point pulled towards the eye, window depth
    let [x, y, z] = transform(frame.view, p[0], p[1], p[2]);
    if (affine) z += bias;
    else {
      const d = Math.hypot(x, y, z), s = d > bias ? 1 - bias / d : 0;
      x *= s, y *= s, z *= s;
    }
    const c = transform(P, x, y, z);
    return !(c[3] > 0) || !(c[2] >= -c[3]) ? 0 : 0.5 * c[2] / c[3] + 0.5;
  };
  const viewProj = new THREE.Matrix4().fromArray(P).multiply(new THREE.Matrix4().fromArray(frame.view)).elements;
  const result = { samples: 0, visible: 0, visibleFraction: 1, hidden: [] };
  const n = points.length, end = route.distance[n - 1];
  const last = Math.floor(options.look_ahead_m / options.sample_spacing_m + 1e-9);
  let seg = 0, run = null;
  for (let k = 0; k <= last; k++) {
    const d = frame.distanceM + k * options.sample_spacing_m;
    if (d > end) break;
    let counted = false, hidden = false, x = 0, y = 0;
    if (d >= route.distance[0]) {
      while (seg + 1 < n && route.distance[seg + 1] < d) seg++;
      let p = points[seg], tunnel = route.tunnel[seg] !== 0;
      if (seg + 1 < n) {
        const d0 = route.distance[seg], d1 = route.distance[seg + 1], t = d1 > d0 ? (d - d0) / (d1 - d0) : 0;
        const a = points[seg], b = points[seg + 1];
        p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])];
        const ta = route.tunnel[seg] !== 0, tb = route.tunnel[seg + 1] !== 0;
        tunnel = t <= 0 ? ta : (t >= 1 ? tb : ta && tb);
      }
      const c = transform(viewProj, p[0], p[1], p[2]);
      if (!tunnel && c[3] > 0 && c[2] >= -c[3] && c[2] <= c[3]) {
        x = (c[0] / c[3] + 1) * 0.5 * width;
        y = (1 - c[1] / c[3]) * 0.5 * height;
        if (x >= 0 && y >= 0 && x < width && y < height) {
          counted = true;
          const bias = options.depth_bias_m + (options.depth_slope_bias_px > 0 ? options.depth_slope_bias_px * slopeM(x, y) : 0);
          hidden = !(biasedDepth(p, bias) <= terrainDepthAt(x, y));
        }
      }
    }
    if (counted) {
      result.samples++;
      if (!hidden) result.visible++;
    }
    if (counted && hidden) {
      if (!run) result.hidden.push(run = []);
      run.push([x, y]);
    } else run = null;
  }
  result.visibleFraction = result.samples > 0 ? result.visible / result.samples : 1;
  return result;
}

// ---- the renderer ------------------------------------------------------------------------------

// The programs as the library compiles them; three.js puts its own #version line first.
function rawMaterial(program, uniforms, options) {
  const strip = (s) => s.replace(/^#version 300 es\n/, '');
  return new THREE.RawShaderMaterial({ glslVersion: THREE.GLSL3, vertexShader: strip(program.vertex),
                                       fragmentShader: strip(program.fragment), uniforms, blending: THREE.NoBlending,
                                       ...options });
}

function integerTarget(width, height, options = {}) {
  return new THREE.WebGLRenderTarget(width, height, {
    type: THREE.UnsignedByteType, format: THREE.RGBAIntegerFormat, internalFormat: 'RGBA8UI',
    minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter, generateMipmaps: false, ...options });
}

// An RGBA8UI texture (terrain.frag's usampler2D, read with texelFetch).
function integerTexture(rgba, width, height) {
  const t = new THREE.DataTexture(rgba, width, height, THREE.RGBAIntegerFormat, THREE.UnsignedByteType);
  Object.assign(t, { internalFormat: 'RGBA8UI', minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter,
                     generateMipmaps: false });
  t.needsUpdate = true;
  return t;
}

// Instanced line segments (line.vert: aStart, aEnd, aColor, aStyle per instance, 4 corners).
function segmentGeometry(capacity) {
  const g = new THREE.InstancedBufferGeometry();
  g.setIndex([0, 1, 2, 2, 1, 3]);  // the corners by gl_VertexID, as the GL renderer's triangle strip
  g.setAttribute('aStart', new THREE.InstancedBufferAttribute(new Float32Array(3 * capacity), 3));
  g.setAttribute('aEnd', new THREE.InstancedBufferAttribute(new Float32Array(3 * capacity), 3));
  const color = new THREE.InstancedBufferAttribute(new Uint8Array(4 * capacity), 4);
  color.gpuType = THREE.IntType;  // uvec4: vertexAttribIPointer
  g.setAttribute('aColor', color);
  g.setAttribute('aStyle', new THREE.InstancedBufferAttribute(new Float32Array(4 * capacity), 4));
  g.instanceCount = 0;
  return g;
}

// Appends the segments of `pairs` ([a, b] ENU points) in one style to a segment geometry.
function addSegments(g, pairs, rgb, widthPx, visibility, throughField) {
  const s = g.attributes.aStart.array, e = g.attributes.aEnd.array, c = g.attributes.aColor.array;
  const st = g.attributes.aStyle.array;
  for (const [a, b] of pairs) {
    const i = g.instanceCount++;
    s.set(a, 3 * i), e.set(b, 3 * i), c.set([...rgb, 255], 4 * i);
    st.set([widthPx, visibility.depth_bias_m, 1 + Math.max(0, visibility.depth_slope_bias_px), throughField ? 1 : 0], 4 * i);
  }
  for (const name of ['aStart', 'aEnd', 'aColor', 'aStyle']) g.attributes[name].needsUpdate = true;
}

class ViewRenderer {
  constructor(canvas, drive, programs) {
    this.drive = drive;
    const W = drive.width, H = drive.height;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false, alpha: false, depth: false,
                                              preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    this.renderer.autoClear = false;
    this.renderer.sortObjects = false;  // draw in order: on depth ties the first drawn wins, as GL_LESS
    this.gl = this.renderer.getContext();
    this.camera = new THREE.Camera();
    this.terrainTarget = integerTarget(W, H, { count: 2 });
    const bits = this.terrainTarget.textures[1];
    Object.assign(bits, { format: THREE.RedIntegerFormat, type: THREE.UnsignedIntType, internalFormat: 'R32UI' });
    this.terrainTarget.depthTexture = new THREE.DepthTexture(W, H, THREE.FloatType);  // DEPTH_COMPONENT32F
    this.lineTarget = integerTarget(W, H, { depthBuffer: false });

    this.field = new THREE.DataTexture(new Float32Array(1), 1, 1, THREE.RedFormat, THREE.FloatType);
    Object.assign(this.field, { internalFormat: 'R32F', minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter });
    this.field.needsUpdate = true;
    this.noTexture = integerTexture(new Uint8Array(4), 1, 1);
    const v3 = () => ({ value: new THREE.Vector3() });
    this.deform = { uEyeHigh: v3(), uEyeLow: v3(), uViewRotation: { value: new THREE.Matrix3() }, uViewOffset: v3(),
                    uProjection: { value: new THREE.Matrix4() }, uFlattening: { value: this.field },
                    uFieldSize: { value: new THREE.Vector2() }, uFieldOrigin: { value: new THREE.Vector2() },
                    uFieldStep: { value: 1 }, uPlaneHeight: { value: 0 } };
    const sh = drive.shading;
    this.terrainUniforms = { ...this.deform, uSun: { value: new THREE.Vector3(...sh.sun_direction) },
                             uAmbient: { value: sh.ambient }, uBaseColor: { value: sh.base_color } };
    this.terrainProgram = programs.terrain;
    this.lineMaterial = rawMaterial(programs.line, {
      ...this.deform, uViewport: { value: new THREE.Vector2(W, H) }, uAffineProjection: { value: false },
      uDepthBits: { value: bits } }, { depthTest: false, depthWrite: false, side: THREE.DoubleSide });
    this.carMaterial = rawMaterial(programs.car, {
      ...this.deform, uCar: v3(), uColor: { value: [...drive.lines.car.rgb, 255] } },
      { depthTest: false, depthWrite: false, side: THREE.DoubleSide });
    const car = new THREE.BufferGeometry();
    car.setAttribute('aOffset', new THREE.BufferAttribute(new Float32Array(6), 2));
    car.setIndex([0, 1, 2]);
    this.car = this.mesh(car, this.carMaterial);
    this.route = this.mesh(segmentGeometry(2 * drive.route.points), this.lineMaterial);

    const composite = new THREE.BufferGeometry();
    composite.setAttribute('position', new THREE.BufferAttribute(new Float32Array([-1, -1, 3, -1, -1, 3]), 2));
    this.composite = new THREE.Scene().add(this.mesh(composite, new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3, depthTest: false, depthWrite: false,
      uniforms: { uTerrain: { value: this.terrainTarget.textures[0] }, uLines: { value: this.lineTarget.texture },
                  uOffset: { value: new THREE.Vector2() } },
      vertexShader: 'in vec2 position;\nvoid main() { gl_Position = vec4(position, 0.0, 1.0); }',
      fragmentShader: `precision highp float; precision highp int; precision highp usampler2D;
        uniform usampler2D uTerrain, uLines; uniform vec2 uOffset; out vec4 oColor;
        void main() {  // the lines and the car over the terrain: what the GL renderer's one colour buffer holds
          ivec2 p = ivec2(gl_FragCoord.xy - uOffset);
          uvec4 l = texelFetch(uLines, p, 0), t = texelFetch(uTerrain, p, 0);
          oColor = vec4(l.a > 0u ? l.rgb : t.rgb, 255.0) / 255.0;
        }` })));
    this.tiles = [];
    this.depthWords = new Uint32Array(4 * W * H);
  }

  mesh(geometry, material) {
    const m = new THREE.Mesh(geometry, material);
    m.frustumCulled = false;  // the programs place the vertices; three.js cannot know where
    return m;
  }

  // A tile: its terrain (ENU positions, normals, its texture as RGB8UI) and its roads as segments.
  addTile(gltf) {
    // Tile format 4 stores ECEF offsets from the tile's lattice origin: in double precision, the
    // origin plus the offset, then the drive's ENU (drive.enu_to_ecef, column-major). Formats 1 to
    // 3 store glTF y-up (east, up, -north) of that ENU.
    const frame = gltf.asset?.extras?.clearroute?.frame;
    const m = this.drive.enu_to_ecef;
    const ecef = frame?.kind === 'ecef-offset' && m ? frame.ecef_origin_m : null;
    const toEnu = (x, y, z, point) => {
      if (!ecef) return [x, -z, y];
      const d = point ? [ecef[0] + x - m[12], ecef[1] + y - m[13], ecef[2] + z - m[14]] : [x, y, z];
      return [0, 4, 8].map((c) => d[0] * m[c] + d[1] * m[c + 1] + d[2] * m[c + 2]);
    };
    const enu = (a, point = true) => {
      const out = new Float32Array(a.count * 3);
      for (let i = 0; i < a.count; i++) out.set(toEnu(a.getX(i), a.getY(i), a.getZ(i), point), 3 * i);
      return out;
    };
    let terrain = null;
    const roads = [];
    gltf.scene.traverse((o) => {
      if (o.isMesh && !terrain) terrain = o;
      if (o.isLineSegments && o.name.startsWith('roads_')) {
        const p = o.geometry.attributes.position, idx = o.geometry.index.array;
        for (let k = 0; k + 1 < idx.length; k += 2)
          roads.push([toEnu(p.getX(idx[k]), p.getY(idx[k]), p.getZ(idx[k]), true),
                      toEnu(p.getX(idx[k + 1]), p.getY(idx[k + 1]), p.getZ(idx[k + 1]), true)]);
      }
    });
    if (!terrain) throw new Error('a tile without terrain');
    const src = terrain.geometry, g = new THREE.BufferGeometry();
    g.setAttribute('aPosition', new THREE.BufferAttribute(enu(src.attributes.position), 3));
    const hasNormals = Boolean(src.attributes.normal);
    g.setAttribute('aNormal', new THREE.BufferAttribute(hasNormals ? enu(src.attributes.normal, false) : new Float32Array(3 * src.attributes.position.count), 3));
    g.setAttribute('aTexcoord', src.attributes.uv ?? new THREE.BufferAttribute(new Float32Array(2 * src.attributes.position.count), 2));
    g.setIndex(src.index);
    const image = terrain.material.map?.image;
    let texture = null;
    if (image) {  // the decoded PNG's bytes, row 0 the top, as the GL renderer uploads them (three.js has no RGB8UI: RGBA8UI)
      const canvas = new OffscreenCanvas(image.width, image.height), ctx = canvas.getContext('2d');
      ctx.drawImage(image, 0, 0);
      texture = integerTexture(new Uint8Array(ctx.getImageData(0, 0, image.width, image.height).data.buffer), image.width, image.height);
    }
    const material = rawMaterial(this.terrainProgram, {
      ...this.terrainUniforms, uShaded: { value: hasNormals && this.drive.shading.ambient < 1 },
      uTexture: { value: texture ?? this.noTexture }, uTextured: { value: Boolean(texture) },
      uTextureSize: { value: new THREE.Vector2(image?.width ?? 0, image?.height ?? 0) } },
      { depthFunc: THREE.LessDepth, side: this.drive.shading.cull_back_faces ? THREE.FrontSide : THREE.DoubleSide });
    const lines = segmentGeometry(roads.length);
    addSegments(lines, roads, this.drive.lines.road.rgb, this.drive.lines.road.width_px, this.drive.visibility, true);
    this.tiles.push({ terrain: this.mesh(g, material), roads: this.mesh(lines, this.lineMaterial) });
  }

  // The frame's uniforms (packDeformation's values, as stored) and, for the deformed view, its field.
  setUniforms(frame, field) {
    const u = frame.uniforms, d = this.deform;
    d.uEyeHigh.value.fromArray(u.eyeHigh);
    d.uEyeLow.value.fromArray(u.eyeLow);
    d.uViewRotation.value.fromArray(u.viewRotation);
    d.uViewOffset.value.fromArray(u.viewOffset);
    d.uProjection.value.fromArray(u.projection);
    d.uFieldSize.value.set(field ? frame.field.nx : 0, field ? frame.field.ny : 0);
    if (!field) return;
    const f = frame.field;
    if (this.field.image.width !== f.nx || this.field.image.height !== f.ny) {
      this.field.dispose();
      this.field.image = { data: field, width: f.nx, height: f.ny };
    } else this.field.image.data.set(field);
    this.field.needsUpdate = true;
    d.uFieldOrigin.value.fromArray(f.origin);
    d.uFieldStep.value = f.step;
    d.uPlaneHeight.value = f.planeHeight;
  }

  // Draws one view at canvas x offset `x` and returns its route visibility (measureVisibility).
  draw(frame, field, route, points, x) {
    const { renderer, gl, drive } = this, W = drive.width, H = drive.height;
    this.setUniforms(frame, field);
    // 1. Terrain: colour and depth bits cleared as the GL renderer clears them.
    renderer.setRenderTarget(this.terrainTarget);
    gl.clearBufferuiv(gl.COLOR, 0, new Uint32Array([...drive.shading.sky, 255]));
    gl.clearBufferuiv(gl.COLOR, 1, new Uint32Array([0x3f800000, 0, 0, 0]));  // the bits of depth 1
    renderer.clear(false, true, false);
    const terrain = new THREE.Scene();
    for (const t of frame.tiles) terrain.add(this.tiles[t].terrain);
    renderer.render(terrain, this.camera);
    // 2. Lines and the car.
    const routeGeometry = this.route.geometry;
    routeGeometry.instanceCount = 0;
    const pairs = (line) => line.slice(1).map((p, k) => [line[k], p]);
    addSegments(routeGeometry, pairs(routeSlice(route, points, 0, frame.distanceM)), drive.lines.past_route.rgb,
                drive.lines.past_route.width_px, drive.visibility, false);
    const routeEnd = route.distance[route.distance.length - 1];
    addSegments(routeGeometry, pairs(routeSlice(route, points, frame.distanceM, routeEnd)), drive.lines.route_ahead.rgb,
                drive.lines.route_ahead.width_px, drive.visibility, false);
    this.car.geometry.attributes.aOffset.array.set(frame.carWedge);
    this.car.geometry.attributes.aOffset.needsUpdate = true;
    this.carMaterial.uniforms.uCar.value.fromArray(frame.car);
    renderer.setRenderTarget(this.lineTarget);
    renderer.setClearColor(0x000000, 0);
    renderer.clear(true, false, false);
    const lines = new THREE.Scene();
    for (const t of frame.tiles) lines.add(this.tiles[t].roads);
    lines.add(this.route, this.car);
    renderer.render(lines, this.camera);
    // The depth bits, rows from the top, for the metric.
    renderer.setRenderTarget(this.terrainTarget);
    gl.readBuffer(gl.COLOR_ATTACHMENT1);
    gl.readPixels(0, 0, W, H, gl.RGBA_INTEGER, gl.UNSIGNED_INT, this.depthWords);
    gl.readBuffer(gl.COLOR_ATTACHMENT0);
    const bits = new Uint32Array(W * H);
    for (let y = 0; y < H; y++)
      for (let i = 0; i < W; i++) bits[y * W + i] = this.depthWords[4 * ((H - 1 - y) * W + i)];
    const visibility = measureVisibility(route, points, frame, new Float32Array(bits.buffer), W, H, drive.visibility);
    // 3. Onto the canvas.
    renderer.setRenderTarget(null);
    renderer.setViewport(x, 0, W, H);
    this.composite.children[0].material.uniforms.uOffset.value.set(x, 0);
    renderer.render(this.composite, this.camera);
    return visibility;
  }

  // The canvas's pixels of the view at x offset `x`, RGB rows from the top, base64.
  pixels(x) {
    const W = this.drive.width, H = this.drive.height, gl = this.gl;
    this.renderer.setRenderTarget(null);
    const rgba = new Uint8Array(4 * W * H);
    gl.readPixels(x, 0, W, H, gl.RGBA, gl.UNSIGNED_BYTE, rgba);
    let text = '';
    const row = new Uint8Array(3 * W);
    for (let y = H - 1; y >= 0; y--) {
      for (let i = 0; i < W; i++) row.set(rgba.subarray(4 * (y * W + i), 4 * (y * W + i) + 3), 3 * i);
      text += String.fromCharCode(...row);
    }
    return btoa(text);
  }
}

// ---- the page ----------------------------------------------------------------------------------

function chart(svg, metrics, onPick) {
  const frames = metrics.frames, w = Number(svg.getAttribute('width')), h = Number(svg.getAttribute('height'));
  const ns = 'http://www.w3.org/2000/svg', pad = 28;
  const lowest = Math.min(0.5, ...frames.flatMap((f) => ['perspective', 'occlusion_free'].map((v) => f[v]?.route_visible_fraction ?? 1)));
  const sx = (i) => pad + (frames.length > 1 ? i / (frames.length - 1) : 0) * (w - pad - 6);
  const sy = (v) => 6 + (1 - (v - lowest) / (1 - lowest)) * (h - 24);
  const add = (name, attrs, text) => {
    const e = document.createElementNS(ns, name);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
    if (text) e.textContent = text;
    return svg.appendChild(e);
  };
  for (const v of [lowest, (lowest + 1) / 2, 1]) {
    add('line', { x1: pad, x2: w - 6, y1: sy(v), y2: sy(v), stroke: '#3a4048' });
    add('text', { x: 2, y: sy(v) + 4, fill: '#9aa3ad', 'font-size': 10 }, `${Math.round(100 * v)}%`);
  }
  for (const [view, colour] of [['perspective', '#9aa3ad'], ['occlusion_free', '#e04040']]) {
    const pts = frames.map((f, i) => (f[view] ? `${sx(i)},${sy(f[view].route_visible_fraction)}` : null)).filter(Boolean);
    if (pts.length) add('polyline', { points: pts.join(' '), fill: 'none', stroke: colour, 'stroke-width': 1.5 });
  }
  const cursor = add('line', { y1: 0, y2: h - 14, stroke: '#f0c040', 'stroke-width': 1.5 });
  svg.addEventListener('click', (e) => {
    const box = svg.getBoundingClientRect(), t = (e.clientX - box.left - pad) / (w - pad - 6);
    onPick(Math.round(Math.min(Math.max(t, 0), 1) * (frames.length - 1)));
  });
  return (i) => { cursor.setAttribute('x1', sx(i)); cursor.setAttribute('x2', sx(i)); };
}

// Dashed ghost of the hidden route samples (the perspective view only).
function drawGhost(ctx, hidden, x) {
  ctx.save();
  ctx.translate(x, 0);
  ctx.setLineDash([7, 5]);
  ctx.lineWidth = 3;
  ctx.strokeStyle = 'rgba(255, 70, 70, 0.95)';
  for (const run of hidden) {
    ctx.beginPath();
    run.forEach(([px, py], k) => (k === 0 ? ctx.moveTo(px, py) : ctx.lineTo(px, py)));
    if (run.length === 1) ctx.lineTo(run[0][0] + 1, run[0][1]);
    ctx.stroke();
  }
  ctx.restore();
}

async function start() {
  const drive = await fetchOk('drive.json', 'json');
  const [buffer, metrics] = await Promise.all([fetchOk(drive.binary, 'arrayBuffer'), fetchOk(drive.metrics, 'json')]);
  const programs = {};
  for (const [name, files] of Object.entries(drive.shaders))
    programs[name] = { vertex: await fetchOk(files.vertex, 'text'), fragment: await fetchOk(files.fragment, 'text') };
  const route = readRoute(buffer, drive);
  const views = drive.views;
  const canvas = $('gl'), overlay = $('overlay');
  const view = new ViewRenderer(canvas, drive, programs);
  const draco = new DRACOLoader().setDecoderPath('lib/three/examples/jsm/libs/draco/');
  const loader = new GLTFLoader().setDRACOLoader(draco).setMeshoptDecoder(MeshoptDecoder);
  for (const [k, tile] of drive.tiles.entries()) {
    $('status').textContent = `loading tile ${k + 1} of ${drive.tiles.length}…`;
    view.addTile(await loader.loadAsync(tile));
  }
  draco.dispose();

  const select = $('view'), scrub = $('scrub'), play = $('play');
  for (const option of [...select.options])
    if (option.value !== 'both' ? !views.includes(option.value) : views.length < 2) option.remove();
  scrub.max = drive.frames - 1;
  const moveCursor = chart($('chart'), metrics, (i) => request(i));
  let current = 0, shown = null, busy = null;

  // Draws frame i in the selected views; resolves to what each view measured.
  async function show(i, mode = select.value) {
    while (busy) await busy;
    let done;
    busy = new Promise((r) => (done = r));
    try {
      const frame = readFrame(buffer, drive.frame_offsets[i]);
      const field = frame.field ? await unpackField(frame.field) : null;
      const list = mode === 'both' ? views : [mode];
      const width = drive.width * list.length;
      if (canvas.width !== width) {
        view.renderer.setSize(width, drive.height, true);
        overlay.width = width;
        overlay.height = drive.height;
      }
      const ctx = overlay.getContext('2d');
      ctx.clearRect(0, 0, overlay.width, overlay.height);
      const result = { frame: i, views: {} };
      list.forEach((name, k) => {
        const deformed = name === 'occlusion-free';
        const points = routePoints(route, frame, deformed);
        const v = view.draw(frame, deformed ? field : null, route, points, k * drive.width);
        result.views[name] = { samples: v.samples, visible: v.visible, visibleFraction: v.visibleFraction, x: k * drive.width };
        if (!deformed) drawGhost(ctx, v.hidden, k * drive.width);
      });
      current = i;
      shown = result;
      scrub.value = i;
      moveCursor(i);
      const m = metrics.frames[i], says = (name) => m[name === 'perspective' ? 'perspective' : 'occlusion_free'];
      $('readout').innerHTML = `frame ${i} of ${drive.frames}, ${(frame.distanceM / 1000).toFixed(2)} km, ${frame.timeS.toFixed(1)} s<br>` +
        list.map((name) => `${name}: ${(100 * result.views[name].visibleFraction).toFixed(1)} % of the route visible here ` +
                 `(metrics.json: ${(100 * (says(name)?.route_visible_fraction ?? NaN)).toFixed(1)} %)`).join('; ');
      return result;
    } finally {
      busy = null;
      done();
    }
  }

  let playing = false;
  async function loop() {
    const t0 = performance.now(), f0 = current;
    while (playing) {
      const next = f0 + Math.floor(((performance.now() - t0) / 1000) * drive.fps);
      if (next >= drive.frames) { setPlaying(false); break; }
      if (next !== current) await show(next);
      await new Promise((r) => requestAnimationFrame(r));
    }
  }
  function setPlaying(on) {
    playing = on;
    play.textContent = on ? 'Pause' : 'Play';
    if (on) loop();
  }
  // The scrub bar and the chart ask for frames faster than software WebGL draws them: draw the
  // latest asked for once the one in hand is done.
  let wanted = null;
  async function request(i) {
    const drawing = wanted !== null;
    wanted = i;
    if (drawing) return;
    while (wanted !== null) {
      const next = wanted;
      await show(next);
      if (wanted === next) wanted = null;
    }
  }
  play.addEventListener('click', () => setPlaying(!playing));
  scrub.addEventListener('input', () => request(Number(scrub.value)));
  select.addEventListener('change', () => request(current));
  for (const e of [play, scrub, select]) e.disabled = false;
  await show(0);
  $('status').textContent = `${drive.frames} frames at ${drive.fps} fps, ${drive.tiles.length} tiles`;
  return { drive, show, pixels: (x) => view.pixels(x), get shown() { return shown; } };
}

window.player = start().catch((e) => {
  $('status').textContent = `error: ${e.message}`;
  $('status').className = 'error';
  console.error(e);
  throw e;
});
