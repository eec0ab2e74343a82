// Browser front-end of slam_viewer. Everything shown comes from the WebSocket
// protocol in ../PROTOCOL.md (the page keeps no other source of truth):
// text messages are JSON, binary ones are keyframe clouds (kind 1) and
// OctoMap voxel changes (kind 2).
//
// Layout of this file: helpers, the scene layers (trajectory, keyframes,
// voxels; plain three.js objects that also work without WebGL), the protocol
// decoder, the 3-D view, the panel, the connection, and the frame loop that
// ties them together. The state for automated tests is `window.rgbdViewer`.

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

// ---------------------------------------------------------------- constants

const PROTOCOL_VERSION = 1;
// The IDL's TrackingStatus order, used only if a status ever arrives as a number.
const STATUS_NAMES = ['INITIALIZED', 'OK', 'VO_ONLY', 'MAP_ONLY', 'LOST'];
const STATUS_COLORS = {
  INITIALIZED: 0x4aa8ff,
  OK: 0x35c46a,
  VO_ONLY: 0xf2a516,
  MAP_ONLY: 0xf2a516,
  LOST: 0xf0483e,
};
const UNKNOWN_STATUS_COLOR = 0x9aa0a6;
const KEYFRAME_COLOR = 0xb48cff;

const MAX_ERRORS = 100;          // newest kept; errorCount counts them all
const FRAME_BUDGET_MS = 25;      // message decoding per frame before yielding
const FALLBACK_FRAME_MS = 250;   // frame without requestAnimationFrame (hidden tab, no WebGL)
const HUD_INTERVAL_MS = 150;
const STALE_POSE_MS = 3000;      // a last pose older than this is shown as stale     // panel refresh at most this often
const RATE_WINDOW_MS = 2000;     // pose rate over the last poses received in this window
const SOFTWARE_FRAME_MS = 200;   // frame cap with a software WebGL rasterizer
const RECONNECT_MIN_MS = 500;
const RECONNECT_MAX_MS = 10000;

// Packed voxel keys (PROTOCOL.md, kind 2; common/voxel_key.hpp).
const KEY_ORIGIN = 32768;
const TREE_DEPTH = 16;
const P16 = 2 ** 16, P32 = 2 ** 32, P48 = 2 ** 48, P53 = 2 ** 53;

// Typed-array views read the wire bytes directly only on little-endian hosts
// (all current browsers); elsewhere the decoder copies through a DataView.
const LITTLE_ENDIAN = new Uint8Array(new Uint16Array([1]).buffer)[0] === 1;

// Colours pass through unchanged: the cloud bytes are camera sRGB and the UI
// colours are CSS hex, so linear-space colour management would only wash out
// the clouds (lighting in gamma space is fine for a viewer).
THREE.ColorManagement.enabled = false;

// ------------------------------------------------------------------ helpers

function statusName(s) {
  if (typeof s === 'string') return s;
  if (Number.isInteger(s) && s >= 0 && s < STATUS_NAMES.length) return STATUS_NAMES[s];
  return null;
}

function statusColor(name) {
  return STATUS_COLORS[name] ?? UNKNOWN_STATUS_COLOR;
}

// True when `a` is an array whose first n entries (from `from`) are finite numbers.
function finiteNumbers(a, n, from = 0) {
  if (!Array.isArray(a) || a.length < from + n) return false;
  for (let i = from; i < from + n; i++) if (!Number.isFinite(a[i])) return false;
  return true;
}

// Turbo colour map (Mikhailov's polynomial fit), t in [0, 1] -> [r, g, b] in [0, 1].
function turbo(t, out) {
  t = Math.min(1, Math.max(0, t));
  const r = 0.13572138 + t * (4.6153926 + t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
  const g = 0.09140261 + t * (2.19418839 + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
  const b = 0.1066733 + t * (12.64194608 + t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
  out[0] = Math.min(1, Math.max(0, r));
  out[1] = Math.min(1, Math.max(0, g));
  out[2] = Math.min(1, Math.max(0, b));
  return out;
}

// The ends of turbo are nearly black; the map uses its brighter middle.
function heightColor(t, out) {
  return turbo(0.08 + 0.84 * t, out);
}

// Line segments of a camera frustum in its own frame (x right, y down, z
// forward), `s` metres deep; the optional tick marks the image's top (-y).
function frustumSegments(s, withUpTick) {
  const w = 0.6 * s, h = 0.45 * s, d = s;
  const c = [[-w, -h, d], [w, -h, d], [w, h, d], [-w, h, d]];
  const seg = [];
  for (const p of c) seg.push([0, 0, 0], p);
  for (let i = 0; i < 4; i++) seg.push(c[i], c[(i + 1) % 4]);
  if (withUpTick) {
    const tip = [0, -1.7 * h, d];
    seg.push([-0.35 * w, -h, d], tip, tip, [0.35 * w, -h, d]);
  }
  return new Float32Array(seg.flat());
}

// Whether WebGL 2 runs on a CPU rasterizer; probed on a throw-away context.
function softwareWebGL() {
  try {
    const gl = document.createElement('canvas').getContext('webgl2');
    if (!gl) return false;
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    const name = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : '';
    gl.getExtension('WEBGL_lose_context')?.loseContext();
    return /swiftshader|llvmpipe|softpipe|software/i.test(name);
  } catch {
    return false;
  }
}

function formatCount(n) {
  return n == null ? '—' : Number(n).toLocaleString('en-US');
}

function formatAge(ms) {
  if (ms == null) return '—';
  if (ms < 1000) return `${Math.round(ms)} ms ago`;
  if (ms < 120000) return `${(ms / 1000).toFixed(1)} s ago`;
  return `${Math.round(ms / 60000)} min ago`;
}

// ------------------------------------------------------- trajectory layer

// The live trajectory as one line with per-vertex status colours, plus the
// current camera as a frustum. Buffers grow by reallocation (doubling) and
// only the appended range is uploaded.
class TrajectoryLayer {
  constructor() {
    this.group = new THREE.Group();
    this.material = new THREE.LineBasicMaterial({ vertexColors: true });
    this.line = new THREE.Line(new THREE.BufferGeometry(), this.material);
    this.line.frustumCulled = false;  // the bounding sphere would go stale as it grows
    this.group.add(this.line);

    const frustum = new THREE.BufferGeometry();
    frustum.setAttribute('position', new THREE.BufferAttribute(frustumSegments(0.3, true), 3));
    this.camera = new THREE.LineSegments(frustum, new THREE.LineBasicMaterial({ color: UNKNOWN_STATUS_COLOR }));
    this.camera.visible = false;
    this.cameraGroup = new THREE.Group();  // toggled separately from the line
    this.cameraGroup.add(this.camera);

    this.bounds = new THREE.Box3();
    this.color = new THREE.Color();
    this.scratch = new THREE.Vector3();
    this.count = 0;
    this._allocate(4096);
  }

  _allocate(capacity) {
    const positions = new Float32Array(capacity * 3);
    const colors = new Float32Array(capacity * 3);
    if (this.count > 0) {
      positions.set(this.positions.subarray(0, this.count * 3));
      colors.set(this.colors.subarray(0, this.count * 3));
    }
    this.positions = positions;
    this.colors = colors;
    this.capacity = capacity;
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3).setUsage(THREE.DynamicDrawUsage));
    geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3).setUsage(THREE.DynamicDrawUsage));
    geometry.setDrawRange(0, this.count);
    this.line.geometry.dispose();  // frees the old GPU buffers
    this.line.geometry = geometry;
    this.uploaded = 0;  // a new geometry uploads everything on first use
    this.changed = true;
  }

  clear() {
    this.count = 0;
    this.bounds.makeEmpty();
    this.camera.visible = false;
    this._allocate(4096);
  }

  append(x, y, z, status) {
    if (this.count === this.capacity) this._allocate(this.capacity * 2);
    const i = this.count * 3;
    this.positions[i] = x;
    this.positions[i + 1] = y;
    this.positions[i + 2] = z;
    this.color.setHex(statusColor(status));
    this.colors[i] = this.color.r;
    this.colors[i + 1] = this.color.g;
    this.colors[i + 2] = this.color.b;
    this.count++;
    this.bounds.expandByPoint(this.scratch.set(x, y, z));
    this.changed = true;
  }

  setCurrent(p, q, status) {
    this.camera.position.set(p[0], p[1], p[2]);
    this.camera.quaternion.set(q[0], q[1], q[2], q[3]).normalize();
    this.camera.material.color.setHex(statusColor(status));
    this.camera.visible = true;
    this.changed = true;
  }

  // Marks what was appended since the last render for upload.
  sync() {
    if (!this.changed) return false;
    const geometry = this.line.geometry;
    geometry.setDrawRange(0, this.count);
    if (this.count > this.uploaded) {
      for (const name of ['position', 'color']) {
        const attr = geometry.getAttribute(name);
        attr.clearUpdateRanges();
        attr.addUpdateRange(this.uploaded * 3, (this.count - this.uploaded) * 3);
        attr.needsUpdate = true;
      }
      this.uploaded = this.count;
    }
    this.changed = false;
    return true;
  }
}

// --------------------------------------------------------- keyframe layer

// One THREE.Points per keyframe cloud, placed at the keyframe's pose (moved
// by later graphs), and every known keyframe pose as a small frustum; the
// markers are one merged LineSegments rebuilt at most once per frame.
class KeyframeLayer {
  constructor() {
    this.cloudGroup = new THREE.Group();
    this.pointMaterial = new THREE.PointsMaterial({ size: 0.02, vertexColors: true, sizeAttenuation: true });
    this.markers = new THREE.LineSegments(new THREE.BufferGeometry(),
      new THREE.LineBasicMaterial({ color: KEYFRAME_COLOR, transparent: true, opacity: 0.8 }));
    this.markers.frustumCulled = false;
    this.markerBase = frustumSegments(0.07, false);
    this.clouds = new Map();  // keyframe id -> THREE.Points
    this.poses = new Map();   // keyframe id -> [x, y, z, qx, qy, qz, qw], from clouds and graphs
    this.graphPoses = new Map();  // keyframe id -> its pose in the newest graph
    this.points = 0;
    this.markersDirty = false;
    this.changed = false;
  }

  clear() {
    for (const cloud of this.clouds.values()) cloud.geometry.dispose();
    this.cloudGroup.clear();
    this.clouds.clear();
    this.poses.clear();
    this.graphPoses.clear();
    this.points = 0;
    this.markersDirty = true;
    this.changed = true;
  }

  setCloud(id, pose, xyz, rgb) {
    const old = this.clouds.get(id);
    if (old) {  // a cloud sent again replaces the old one
      this.points -= old.geometry.getAttribute('position').count;
      old.geometry.dispose();
      this.cloudGroup.remove(old);
    }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(xyz, 3));
    geometry.setAttribute('color', new THREE.BufferAttribute(rgb, 3, true));  // u8 -> [0, 1]
    geometry.computeBoundingSphere();
    const cloud = new THREE.Points(geometry, this.pointMaterial);
    cloud.userData.id = id;
    this.clouds.set(id, cloud);
    this.cloudGroup.add(cloud);
    this.points += xyz.length / 3;
    // A graph that already moved this keyframe (its topic can overtake the
    // keyframe's) is newer than the pose the cloud was sent with.
    this.setPose(id, this.graphPoses.get(id) ?? pose);
  }

  setGraphPose(id, pose) {
    this.graphPoses.set(id, pose);
    this.setPose(id, pose);
  }

  setPose(id, pose) {
    this.poses.set(id, pose);
    const cloud = this.clouds.get(id);
    if (cloud) {
      cloud.position.set(pose[0], pose[1], pose[2]);
      cloud.quaternion.set(pose[3], pose[4], pose[5], pose[6]).normalize();
    }
    this.markersDirty = true;
    this.changed = true;
  }

  setPointSize(size) {
    this.pointMaterial.size = size;
    this.changed = true;
  }

  // The markers' world-space segments, rebuilt from every known pose.
  _rebuildMarkers() {
    const base = this.markerBase;
    const out = new Float32Array(this.poses.size * base.length);
    const m = new THREE.Matrix4(), p = new THREE.Vector3(), q = new THREE.Quaternion();
    const one = new THREE.Vector3(1, 1, 1), v = new THREE.Vector3();
    let k = 0;
    for (const pose of this.poses.values()) {
      m.compose(p.set(pose[0], pose[1], pose[2]), q.set(pose[3], pose[4], pose[5], pose[6]).normalize(), one);
      for (let j = 0; j < base.length; j += 3, k += 3) v.fromArray(base, j).applyMatrix4(m).toArray(out, k);
    }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(out, 3));
    this.markers.geometry.dispose();
    this.markers.geometry = geometry;
    this.markersDirty = false;
  }

  // Before a render: the markers follow the poses.
  sync() {
    if (!this.changed) return false;
    if (this.markersDirty) this._rebuildMarkers();
    this.changed = false;
    return true;
  }
}

// ------------------------------------------------------------ voxel layer

// The occupied OctoMap leaves as one InstancedMesh of unit boxes, each scaled
// to its leaf and coloured by height. A key -> instance index map with
// swap-remove keeps the instances packed; capacity grows by reallocating the
// mesh. Only the touched index range is uploaded each frame.
class VoxelLayer {
  constructor() {
    this.group = new THREE.Group();
    this.geometry = new THREE.BoxGeometry(1, 1, 1);
    this.material = new THREE.MeshLambertMaterial({ color: 0xffffff });
    this.mesh = null;
    this.capacity = 0;
    this.count = 0;
    this.keys = new Float64Array(0);   // instance index -> packed key
    this.index = new Map();            // packed key -> instance index
    this.rgb = [0, 0, 0];
    this._resetState();
  }

  // The map's z is up (a gravity-aligned frame) rather than -y (the first
  // camera's frame): heights for the colours follow.
  setZUp(on) {
    if (this.zUp === on) return;
    this.zUp = on;
    this.heightLo = Infinity;
    this.heightHi = -Infinity;
    this.recolor = true;
    this.changed = true;
  }

  _height(m, o) {
    return this.zUp ? m[o + 14] : -m[o + 13];
  }

  _resetState() {
    this.heightLo = Infinity;   // colour range (height: z or -y), grows only
    this.heightHi = -Infinity;
    this.recolor = false;
    this.dirtyLo = Infinity;    // instance index range to upload
    this.dirtyHi = -1;
    this.changed = true;
    this.resolution = null;
  }

  clear() {
    this.index.clear();
    this.count = 0;
    if (this.mesh) this.mesh.count = 0;
    this._resetState();
  }

  _ensureCapacity(n) {
    if (n <= this.capacity) return;
    let capacity = Math.max(1024, this.capacity);
    while (capacity < n) capacity *= 2;
    const mesh = new THREE.InstancedMesh(this.geometry, this.material, capacity);
    mesh.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
    mesh.instanceColor = new THREE.InstancedBufferAttribute(new Float32Array(capacity * 3), 3);
    mesh.instanceColor.setUsage(THREE.DynamicDrawUsage);
    mesh.frustumCulled = false;  // its bounding sphere would go stale as voxels change
    const keys = new Float64Array(capacity);
    if (this.mesh) {
      mesh.instanceMatrix.array.set(this.mesh.instanceMatrix.array.subarray(0, this.count * 16));
      mesh.instanceColor.array.set(this.mesh.instanceColor.array.subarray(0, this.count * 3));
      keys.set(this.keys.subarray(0, this.count));
      this.group.remove(this.mesh);
      this.mesh.dispose();  // frees the old instance buffers; geometry and material are shared
    }
    mesh.count = this.count;
    this.mesh = mesh;
    this.keys = keys;
    this.capacity = capacity;
    this.group.add(mesh);
    this.dirtyLo = 0;  // the new mesh uploads everything anyway
    this.dirtyHi = this.count - 1;
  }

  _touch(i) {
    if (i < this.dirtyLo) this.dirtyLo = i;
    if (i > this.dirtyHi) this.dirtyHi = i;
    this.changed = true;
  }

  _writeColor(i, height) {
    const span = this.heightHi - this.heightLo;
    heightColor(span > 0 ? (height - this.heightLo) / span : 0.5, this.rgb);
    this.mesh.instanceColor.array.set(this.rgb, i * 3);
  }

  // Adds the leaf with packed key `key` (valid, see validVoxelKey); a key
  // already present is updated in place and gives false.
  add(key, resolution, expectedTotal) {
    let i = this.index.get(key);
    const isNew = i === undefined;
    if (isNew) {
      this._ensureCapacity(Math.max(this.count + 1, expectedTotal));
      i = this.count++;
      this.index.set(key, i);
      this.keys[i] = key;
    }
    const depth = Math.floor(key / P48);
    let rest = key - depth * P48;
    const kz = Math.floor(rest / P32);
    rest -= kz * P32;
    const ky = Math.floor(rest / P16);
    const kx = rest - ky * P16;
    const size = resolution * 2 ** (TREE_DEPTH - depth);
    const half = size / 2;
    const cx = (kx - KEY_ORIGIN) * resolution + half;
    const cy = (ky - KEY_ORIGIN) * resolution + half;
    const cz = (kz - KEY_ORIGIN) * resolution + half;
    // Axis-aligned box: scale on the diagonal, centre in the last column.
    const m = this.mesh.instanceMatrix.array, o = i * 16;
    m.fill(0, o, o + 16);
    m[o] = size; m[o + 5] = size; m[o + 10] = size; m[o + 15] = 1;
    m[o + 12] = cx; m[o + 13] = cy; m[o + 14] = cz;
    const height = this.zUp ? cz : -cy;
    if (height < this.heightLo || height > this.heightHi) {
      // Grow the colour range with some headroom so it rarely changes again.
      this.heightLo = Math.min(this.heightLo, height - 0.25);
      this.heightHi = Math.max(this.heightHi, height + 0.25);
      this.recolor = true;
    }
    this._writeColor(i, height);
    this._touch(i);
    return isNew;
  }

  // Removes a leaf by moving the last instance into its slot; false if absent.
  remove(key) {
    const i = this.index.get(key);
    if (i === undefined) return false;
    const last = --this.count;
    if (i !== last) {
      const m = this.mesh.instanceMatrix.array, c = this.mesh.instanceColor.array;
      m.copyWithin(i * 16, last * 16, last * 16 + 16);
      c.copyWithin(i * 3, last * 3, last * 3 + 3);
      const moved = this.keys[last];
      this.keys[i] = moved;
      this.index.set(moved, i);
      this._touch(i);
    }
    this.index.delete(key);
    this.changed = true;
    return true;
  }

  // Floor estimate for the grid: a high percentile of the leaves' bottom
  // faces (largest y, as y points down), robust to a few stray voxels.
  floorY() {
    if (this.count === 0) return null;
    const m = this.mesh.instanceMatrix.array;
    const step = Math.max(1, Math.floor(this.count / 4000));
    const ys = [];
    for (let i = 0; i < this.count; i += step) ys.push(m[i * 16 + 13] + m[i * 16] / 2);
    ys.sort((a, b) => a - b);
    return ys[Math.min(ys.length - 1, Math.floor(ys.length * 0.98))];
  }

  // Before a render: recolours if the height range grew, and marks the
  // instance range touched since the last render for upload.
  sync() {
    if (!this.changed) return false;
    if (this.mesh) {
      if (this.recolor) {
        const m = this.mesh.instanceMatrix.array;
        if (this.recolor && !Number.isFinite(this.heightLo)) {
          for (let i = 0; i < this.count; i++) {
            const h = this._height(m, i * 16);
            this.heightLo = Math.min(this.heightLo, h - 0.25);
            this.heightHi = Math.max(this.heightHi, h + 0.25);
          }
        }
        for (let i = 0; i < this.count; i++) this._writeColor(i, this._height(m, i * 16));
        this.dirtyLo = 0;
        this.dirtyHi = Math.max(this.dirtyHi, this.count - 1);
        this.recolor = false;
      }
      this.mesh.count = this.count;
      const hi = Math.min(this.dirtyHi, this.count - 1);
      if (hi >= this.dirtyLo) {
        const n = hi - this.dirtyLo + 1;
        for (const [attr, size] of [[this.mesh.instanceMatrix, 16], [this.mesh.instanceColor, 3]]) {
          attr.clearUpdateRanges();
          attr.addUpdateRange(this.dirtyLo * size, n * size);
          attr.needsUpdate = true;
        }
      }
    }
    this.dirtyLo = Infinity;
    this.dirtyHi = -1;
    this.changed = false;
    return true;
  }
}

// A packed key is valid when below 2^53, its depth is 1..16 and the key bits
// below that depth are clear (common/voxel_key.hpp, voxel_key_valid).
function validVoxelKey(key) {
  if (!Number.isInteger(key) || key < 0 || key >= P53) return false;
  const depth = Math.floor(key / P48);
  if (depth < 1 || depth > TREE_DEPTH) return false;
  let rest = key - depth * P48;
  const kz = Math.floor(rest / P32);
  rest -= kz * P32;
  const ky = Math.floor(rest / P16);
  const kx = rest - ky * P16;
  const align = 2 ** (TREE_DEPTH - depth);
  return kx % align === 0 && ky % align === 0 && kz % align === 0;
}

// --------------------------------------------------------------- the model

// Everything the page knows, as the protocol builds it. `state` is the
// object published as window.rgbdViewer; the layers hold the geometry.
class Model {
  constructor(state) {
    this.state = state;
    this.trajectory = new TrajectoryLayer();
    this.keyframes = new KeyframeLayer();
    this.voxels = new VoxelLayer();
    this.layers = [this.trajectory, this.keyframes, this.voxels];
    this.statusReceived = new Map();  // process -> performance.now() of its last status
    this.poseArrivals = [];           // arrival times of live poses, for the rate
    this.lastPoseAt = null;
    this.firstPoseAt = null;
    this.sessionChanged = false;      // a hello since the view last looked
  }

  error(text) {
    const s = this.state;
    s.errorCount++;
    s.errors.push(text);
    if (s.errors.length > MAX_ERRORS) s.errors.splice(0, s.errors.length - MAX_ERRORS);
    console.warn('rgbd viewer:', text);
  }

  // One WebSocket message (string or ArrayBuffer); never throws.
  handle(data, arrivedAt) {
    this.state.messages++;
    try {
      if (typeof data === 'string') this._text(data, arrivedAt);
      else {
        this.state.binaryMessages++;
        this._binary(data);
      }
    } catch (e) {
      this.error(`message handler failed: ${e && e.message ? e.message : e}`);
    }
  }

  // ---- text messages

  _text(text, arrivedAt) {
    let msg;
    try {
      msg = JSON.parse(text);
    } catch {
      this.error(`bad JSON (${text.length} bytes): ${text.slice(0, 60)}`);
      return;
    }
    if (msg === null || typeof msg !== 'object' || typeof msg.type !== 'string') {
      this.error('text message without a string "type"');
      return;
    }
    switch (msg.type) {
      case 'hello': return this._hello(msg);
      case 'snapshot_end': this.state.snapshotDone = true; return;
      case 'trajectory': return this._trajectory(msg);
      case 'pose': return this._pose(msg, arrivedAt);
      case 'graph': return this._graph(msg);
      case 'status': return this._status(msg);
      case 'counters': this.state.counters = msg; return;
      default: this.error(`unknown message type "${msg.type}"`);
    }
  }

  // hello starts every snapshot (also a resync): clear everything first.
  _hello(msg) {
    if (msg.protocol !== PROTOCOL_VERSION) this.error(`hello: protocol ${msg.protocol}, page speaks ${PROTOCOL_VERSION}`);
    const s = this.state;
    s.hellos++;
    s.session = msg.session ?? null;
    s.viewer = typeof msg.viewer === 'string' ? msg.viewer : '';
    s.snapshotDone = false;
    s.poses = 0;
    s.lastPose = null;
    s.keyframes = 0;
    s.graphKeyframes = 0;
    s.cloudPoints = 0;
    s.voxels = 0;
    s.resolution = null;
    s.mapVersion = null;
    s.graphVersion = null;
    s.status = {};
    this.statusReceived.clear();
    this.poseArrivals.length = 0;
    this.lastPoseAt = null;
    this.firstPoseAt = null;
    this.trajectory.clear();
    this.keyframes.clear();
    this.voxels.clear();
    this.sessionChanged = true;
  }

  // The frame the poses and the map are in (older viewers send none).
  _setFrame(msg) {
    if (typeof msg.frame === 'string') this.state.frame = msg.frame;
    if (typeof msg.gravity_aligned === 'boolean') this.state.gravityAligned = msg.gravity_aligned;
  }

  _trajectory(msg) {
    if (!Array.isArray(msg.poses)) return this.error('trajectory: "poses" is not an array');
    this._setFrame(msg);
    let bad = 0, last = null;
    for (const row of msg.poses) {
      const status = Array.isArray(row) ? statusName(row[9]) : null;
      if (!finiteNumbers(row, 9) || status === null) {
        bad++;
        continue;
      }
      this.trajectory.append(row[2], row[3], row[4], status);
      last = row;
    }
    if (last) {
      this._setLastPose({ seq: last[0], t: last[1], p: last.slice(2, 5), q: last.slice(5, 9), status: statusName(last[9]) });
    }
    if (bad) this.error(`trajectory: ${bad} malformed pose row(s) skipped`);
    this.state.poses = this.trajectory.count;
  }

  _pose(msg, arrivedAt) {
    const status = statusName(msg.status);
    if (!Number.isFinite(msg.seq) || !finiteNumbers(msg.p, 3) || !finiteNumbers(msg.q, 4) || status === null) {
      return this.error(`pose: malformed (seq ${msg.seq})`);
    }
    const p = msg.p.slice(0, 3), q = msg.q.slice(0, 4);
    this._setFrame(msg);
    this.trajectory.append(p[0], p[1], p[2], status);
    this._setLastPose({ seq: msg.seq, t: msg.t, p, q, status,
      keyframe_id: msg.keyframe_id, map_matches: msg.map_matches });
    this.state.poses = this.trajectory.count;
    this.poseArrivals.push(arrivedAt);
    this.lastPoseAt = arrivedAt;
    if (this.firstPoseAt == null) this.firstPoseAt = arrivedAt;
  }

  _setLastPose(pose) {
    this.state.lastPose = pose;
    this.trajectory.setCurrent(pose.p, pose.q, pose.status);
  }

  _graph(msg) {
    if (!Number.isFinite(msg.version) || !Array.isArray(msg.keyframes)) {
      return this.error('graph: needs a numeric "version" and a "keyframes" array');
    }
    let bad = 0;
    for (const row of msg.keyframes) {
      if (!finiteNumbers(row, 8)) {
        bad++;
        continue;
      }
      this.keyframes.setGraphPose(row[0], row.slice(1, 8));
    }
    if (bad) this.error(`graph ${msg.version}: ${bad} malformed keyframe row(s) skipped`);
    this.state.graphVersion = msg.version;
    this.state.graphKeyframes = msg.keyframes.length - bad;
  }

  _status(msg) {
    if (typeof msg.process !== 'string' || msg.process === '') return this.error('status: no "process"');
    this.state.status[msg.process] = msg;
    this.statusReceived.set(msg.process, performance.now());
  }

  // ---- binary messages

  _binary(buf) {
    if (!(buf instanceof ArrayBuffer)) return this.error('binary message is not an ArrayBuffer');
    if (buf.byteLength < 4) return this.error(`binary message of ${buf.byteLength} bytes`);
    const kind = new DataView(buf).getUint32(0, true);
    if (kind === 1) return this._cloud(buf);
    if (kind === 2) return this._voxels(buf);
    this.error(`binary message of unknown kind ${kind}`);
  }

  // Kind 1: u32 kind, u32 n, f64 id, f32[7] pose, f32[3n] xyz, u8[3n] rgb.
  _cloud(buf) {
    const dv = new DataView(buf);
    if (buf.byteLength < 44) return this.error(`cloud: ${buf.byteLength} bytes, header needs 44`);
    const n = dv.getUint32(4, true);
    const expected = 44 + 15 * n;
    if (buf.byteLength !== expected) return this.error(`cloud: ${buf.byteLength} bytes, ${n} points need ${expected}`);
    const id = dv.getFloat64(8, true);
    if (!Number.isInteger(id)) return this.error(`cloud: keyframe id ${id} is not an integer`);
    const pose = [];
    for (let i = 0; i < 7; i++) pose.push(dv.getFloat32(16 + 4 * i, true));
    if (!pose.every(Number.isFinite) || Math.hypot(pose[3], pose[4], pose[5], pose[6]) < 1e-6) {
      return this.error(`cloud ${id}: bad pose`);
    }
    let xyz;
    if (LITTLE_ENDIAN) {
      xyz = new Float32Array(buf, 44, 3 * n);  // offset 44 is 4-aligned: a view, no copy
    } else {
      xyz = new Float32Array(3 * n);
      for (let i = 0; i < 3 * n; i++) xyz[i] = dv.getFloat32(44 + 4 * i, true);
    }
    const rgb = new Uint8Array(buf, 44 + 12 * n, 3 * n);
    for (let i = 0; i < xyz.length; i++) {
      if (!Number.isFinite(xyz[i])) return this.error(`cloud ${id}: non-finite point coordinate`);
    }
    this.keyframes.setCloud(id, pose, xyz, rgb);
    this.state.keyframes = this.keyframes.clouds.size;
    this.state.cloudPoints = this.keyframes.points;
  }

  // Kind 2: u32 kind, u32 flags, f64 map_version, f64 resolution,
  // u32 added, u32 removed, f64[added] keys, f64[removed] keys. Validated
  // whole before anything is applied, so a refused message changes nothing.
  _voxels(buf) {
    const dv = new DataView(buf);
    if (buf.byteLength < 32) return this.error(`voxels: ${buf.byteLength} bytes, header needs 32`);
    const flags = dv.getUint32(4, true);
    const version = dv.getFloat64(8, true);
    const resolution = dv.getFloat64(16, true);
    const added = dv.getUint32(24, true);
    const removed = dv.getUint32(28, true);
    const expected = 32 + 8 * (added + removed);
    if (buf.byteLength !== expected) {
      return this.error(`voxels: ${buf.byteLength} bytes, ${added}+${removed} keys need ${expected}`);
    }
    if (!(resolution > 0 && resolution < 100)) return this.error(`voxels: bad resolution ${resolution}`);
    if (!Number.isFinite(version)) return this.error('voxels: bad map_version');
    let keys;
    if (LITTLE_ENDIAN) {
      keys = new Float64Array(buf, 32, added + removed);  // offset 32 is 8-aligned
    } else {
      keys = new Float64Array(added + removed);
      for (let i = 0; i < keys.length; i++) keys[i] = dv.getFloat64(32 + 8 * i, true);
    }
    for (let i = 0; i < keys.length; i++) {
      if (!validVoxelKey(keys[i])) return this.error(`voxels ${version}: invalid packed key ${keys[i]}`);
    }
    const reset = (flags & 1) !== 0;
    const layer = this.voxels;
    if (reset) layer.clear();
    layer.resolution = resolution;
    // added and removed are disjoint (common/map_update.hpp), so the order
    // does not matter; removals first keeps the capacity lowest.
    // A key removed but absent, or added but present, means the page's
    // mirror and the server's differ: reported, applied as far as it goes.
    let missing = 0, present = 0;
    for (let i = added; i < keys.length; i++) if (!layer.remove(keys[i])) missing++;
    const total = layer.count + added;
    for (let i = 0; i < added; i++) if (!layer.add(keys[i], resolution, total)) present++;
    if (missing) this.error(`voxels ${version}: ${missing} removed key(s) were not present`);
    if (present) this.error(`voxels ${version}: ${present} added key(s) were already present`);
    this.state.voxels = layer.count;
    this.state.mapVersion = version;
    this.state.resolution = resolution;
  }

  // ---- derived values

  // Live poses received per second over the last RATE_WINDOW_MS. The
  // window is never taken shorter than a second, so the burst a busy page
  // gets at start-up (socket buffered while the script loaded) shows as a
  // bounded spike, not thousands of Hz.
  poseRate(now) {
    const a = this.poseArrivals;
    while (a.length && a[0] < now - RATE_WINDOW_MS) a.shift();
    if (a.length === 0) return 0;
    const since = this.firstPoseAt == null ? 0 : now - this.firstPoseAt;
    return a.length / (Math.max(1000, Math.min(RATE_WINDOW_MS, since)) / 1000);
  }
}

// ---------------------------------------------------------------- the view

// The WebGL view: renderer, camera, controls, fitting and following. If
// WebGL is unavailable it stays inert (`available` false) and says so.
class View {
  constructor(container, note, model) {
    this.model = model;
    this.note = note;
    this.available = false;
    this.dirty = true;
    this.lost = false;
    this.frames = 0;
    this.onChange = () => {};

    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x101318);
    this.grid = new THREE.GridHelper(40, 40, 0x3a4350, 0x232a33);
    this.scene.add(this.grid);
    const sky = new THREE.HemisphereLight(0xffffff, 0x404850, 1.6);
    sky.position.set(0, -1, 0);  // world -y is up
    this.scene.add(sky);
    const sun = new THREE.DirectionalLight(0xffffff, 1.2);
    sun.position.set(3, -8, -4);
    this.scene.add(sun);
    // Everything the map holds, in its frame: turned so that a
    // gravity-aligned map's z (up) shows as the page's -y (up), its floor
    // z = 0 on the grid.
    this.world = new THREE.Group();
    this.zUp = false;
    this.scene.add(this.world);
    this.world.add(model.voxels.group, model.keyframes.cloudGroup, model.keyframes.markers,
      model.trajectory.group, model.trajectory.cameraGroup);

    // The world is camera-style (y down): orbit around -y as "up".
    this.camera = new THREE.PerspectiveCamera(55, 1, 0.02, 2000);
    this.camera.up.set(0, -1, 0);
    this.camera.position.set(0, -3, -5);

    this.follow = false;
    this.autoFit = true;         // until the user moves the view
    this.fitSphere = null;       // what the last automatic fit covered
    this.followAnchor = new THREE.Vector3();
    this.floorCheckedAt = 0;

    // A software rasterizer (SwiftShader, llvmpipe: machines without a GPU)
    // spends a CPU core per frame on a big map: no multisampling, device
    // pixels only, and at most a few frames a second there.
    this.software = softwareWebGL();
    this.minFrameMs = this.software ? SOFTWARE_FRAME_MS : 0;
    this.lastRenderAt = -Infinity;
    try {
      this.renderer = new THREE.WebGLRenderer({ antialias: !this.software, powerPreference: 'low-power' });
    } catch (e) {
      this.showNote('3-D view unavailable: no WebGL');
      // Without a view its controls only mislead; the panel carries on.
      for (const el of container.querySelectorAll('.toolbar, .hint')) el.hidden = true;
      return;
    }
    this.renderer.outputColorSpace = THREE.LinearSRGBColorSpace;  // see ColorManagement above
    this.renderer.setPixelRatio(this.software ? 1 : Math.min(window.devicePixelRatio || 1, 2));
    container.appendChild(this.renderer.domElement);
    this.available = true;

    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = true;
    this.controls.dampingFactor = 0.15;
    this.controls.addEventListener('change', () => this.requestRender());
    this.controls.addEventListener('start', () => { this.autoFit = false; });

    new ResizeObserver(() => this._resize(container)).observe(container);
    this._resize(container);
    const canvas = this.renderer.domElement;
    canvas.addEventListener('webglcontextlost', (e) => {
      e.preventDefault();  // lets the browser restore it
      this.lost = true;
      this.showNote('3-D view paused: WebGL context lost');
    });
    canvas.addEventListener('webglcontextrestored', () => {
      this.lost = false;
      this.note.hidden = true;
      this.requestRender();
    });
  }

  get webgl() {
    return this.available && !this.lost;
  }

  showNote(text) {
    this.note.textContent = text;
    this.note.hidden = false;
  }

  requestRender() {
    this.dirty = true;
    this.onChange();
  }

  _resize(container) {
    const w = Math.max(1, container.clientWidth), h = Math.max(1, container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  setVisible(object, visible) {
    object.visible = visible;
    this.requestRender();
  }

  setFollow(on) {
    this.follow = on;
    if (on) this.followAnchor.copy(this.controls ? this.controls.target : new THREE.Vector3());
    this.requestRender();
  }

  // Frames the sphere from behind and above the first camera's view.
  fit(sphere) {
    const r = Math.max(sphere.radius, 1.0);
    const dist = r / Math.sin(THREE.MathUtils.degToRad(this.camera.fov / 2)) * 1.05;
    const dir = new THREE.Vector3(0.35, -0.65, -0.68).normalize();
    this.camera.position.copy(sphere.center).addScaledVector(dir, dist);
    if (this.controls) {
      this.controls.target.copy(sphere.center);
      this.controls.update();
    } else {
      this.camera.lookAt(sphere.center);
    }
    this.grid.position.x = Math.round(sphere.center.x);
    this.grid.position.z = Math.round(sphere.center.z);
    this.requestRender();
  }

  // Everything the page shows: trajectory, keyframes and voxels.
  contentSphere() {
    const box = this.model.trajectory.bounds.clone();
    for (const pose of this.model.keyframes.poses.values()) box.expandByPoint(new THREE.Vector3(pose[0], pose[1], pose[2]));
    const vox = this.model.voxels;
    if (vox.count > 0 && vox.mesh) {
      vox.mesh.computeBoundingBox();
      box.union(vox.mesh.boundingBox);
    }
    return box.isEmpty() ? null : box.getBoundingSphere(new THREE.Sphere());
  }

  fitAll() {
    const sphere = this.contentSphere();
    if (sphere) this.fit(sphere.applyMatrix4(this.world.matrixWorld));
  }

  // Follows the frame the poses name: z up, or the first camera's -y.
  _applyFrame() {
    const zUp = this.model.state.gravityAligned;
    if (zUp === this.zUp) return;
    this.zUp = zUp;
    this.world.rotation.x = zUp ? Math.PI / 2 : 0;
    this.world.updateMatrixWorld(true);
    this.model.voxels.setZUp(zUp);
    this.floorCheckedAt = 0;
    this.fitSphere = null;
    this.dirty = true;
  }

  // Automatic framing once the snapshot is in, and again while the user has
  // not touched the view and the trajectory leaves what was framed. After a
  // hello (reconnect, resync, new run) the new trajectory is framed afresh,
  // unless the user has taken over the view.
  _autoFit() {
    const traj = this.model.trajectory;
    if (this.model.sessionChanged) {
      this.model.sessionChanged = false;
      this.fitSphere = null;
    }
    if (!this.autoFit || this.follow || traj.count === 0 || !this.model.state.snapshotDone) return;
    const bounds = traj.bounds.clone().applyMatrix4(this.world.matrixWorld);
    const sphere = bounds.getBoundingSphere(new THREE.Sphere());
    const last = this.fitSphere;
    const outside = !last || !last.containsPoint(bounds.min) || !last.containsPoint(bounds.max);
    if (!outside) return;
    sphere.radius = Math.max(1.0, sphere.radius * 1.3);  // headroom: refit rarely
    this.fitSphere = sphere;
    this.fit(sphere);
  }

  _follow() {
    const pose = this.model.state.lastPose;
    if (!this.follow || !pose || !this.controls) return;
    const delta = new THREE.Vector3(pose.p[0], pose.p[1], pose.p[2])
      .applyMatrix4(this.world.matrixWorld).sub(this.followAnchor);
    if (delta.lengthSq() === 0) return;
    this.camera.position.add(delta);
    this.controls.target.add(delta);
    this.followAnchor.add(delta);
    this.dirty = true;
  }

  // The grid lies on the floor: z = 0 of a gravity-aligned map, else the
  // estimated floor (else the lowest camera).
  _placeGrid(now) {
    if (now - this.floorCheckedAt < 1000) return;
    this.floorCheckedAt = now;
    if (this.zUp) {
      if (this.grid.position.y !== 0) {
        this.grid.position.y = 0;
        this.dirty = true;
      }
      return;
    }
    const floor = this.model.voxels.floorY();
    const y = floor ?? (this.model.trajectory.count ? this.model.trajectory.bounds.max.y : 0);
    if (y !== this.grid.position.y) {
      this.grid.position.y = y;
      this.dirty = true;
    }
  }

  // One animation frame. Returns 0 when idle, else the milliseconds after
  // which another frame is wanted (controls still moving, or a render held
  // back by the software frame cap).
  update(now, sceneChanged) {
    if (sceneChanged) this.dirty = true;
    this._applyFrame();
    this._autoFit();
    this._follow();
    this._placeGrid(now);
    if (!this.webgl) return 0;
    const moving = this.controls.update();
    if (moving) this.dirty = true;
    if (!this.dirty || document.hidden) return moving ? 1 : 0;
    const wait = this.lastRenderAt + this.minFrameMs - now;
    if (wait > 0) return wait;
    // Layers hand their accumulated changes to three only right before a
    // render, so frames that skip rendering lose no update range.
    for (const layer of this.model.layers) layer.sync();
    this.renderer.render(this.scene, this.camera);
    this.lastRenderAt = now;
    this.frames++;
    this.dirty = false;
    return moving ? 1 : 0;
  }
}

// --------------------------------------------------------------- the panel

// The side panel. Writes the DOM only where a value changed, at most every
// HUD_INTERVAL_MS, so a busy stream costs little layout work.
class Hud {
  constructor(model) {
    this.model = model;
    this.el = {};
    for (const id of ['conn', 'conn-detail', 'track-status', 'pose-rate', 'pose-seq', 'pose-p', 'pose-kf',
      'pose-age', 'poses', 'keyframes', 'graph-version', 'map-version', 'voxels', 'resolution',
      'cloud-points', 'legend-lo', 'legend-hi', 'legend-bar', 'processes', 'counters', 'errors-section',
      'error-count', 'errors', 'rgbd-state']) {
      this.el[id] = document.getElementById(id);
    }
    this.lastUpdate = -Infinity;
    this.lastErrors = -1;
    this.lastProcesses = '';
    this.lastCounters = null;
    this._paintLegend();
  }

  _paintLegend() {
    const stops = [];
    const rgb = [0, 0, 0];
    for (let i = 0; i <= 8; i++) {
      heightColor(i / 8, rgb);
      stops.push(`rgb(${rgb.map((c) => Math.round(c * 255)).join(',')}) ${i * 12.5}%`);
    }
    this.el['legend-bar'].style.background = `linear-gradient(to right, ${stops.join(', ')})`;
  }

  _set(id, text) {
    const el = this.el[id];
    if (el.textContent !== text) el.textContent = text;
  }

  _setClass(id, cls) {
    const el = this.el[id];
    if (el.className !== cls) el.className = cls;
  }

  maybeUpdate(now, force = false) {
    if (!force && now - this.lastUpdate < HUD_INTERVAL_MS) return;
    this.lastUpdate = now;
    const s = this.model.state;
    s.poseRateHz = Math.round(this.model.poseRate(now) * 10) / 10;
    this._connection(s);
    this._tracking(s, now);
    this._map(s);
    this._processes(s, now);
    this._counters(s);
    this._errors(s);
    this._set('rgbd-state', JSON.stringify(s));
  }

  _connection(s) {
    this._set('conn', s.connection);
    this._setClass('conn', `badge conn-${s.connection}`);
    let detail = s.connectionDetail || '';
    if (s.connected && !s.snapshotDone) detail = 'loading snapshot…';
    else if (s.connected) detail = `${s.viewer || 'viewer'} · session ${s.session ?? '—'}`;
    this._set('conn-detail', detail || '\u00a0');
  }

  _tracking(s, now) {
    const pose = s.lastPose;
    const live = this.model.lastPoseAt;
    // A status the robot no longer confirms must not look current.
    const stale = pose && (!s.connected || live == null || now - live > STALE_POSE_MS);
    this._set('track-status', pose ? `${pose.status}${stale ? ' · stale' : ''}` : 'no pose');
    this._setClass('track-status', `badge status-${pose ? pose.status : 'none'}${stale ? ' stale' : ''}`);
    this._set('pose-rate', s.poseRateHz > 0 ? `${s.poseRateHz.toFixed(1)} Hz` : '— Hz');
    this._set('pose-seq', pose ? String(pose.seq) : '—');
    this._set('pose-p', pose ? pose.p.map((v) => v.toFixed(2)).join(', ') : '—');
    this._set('pose-kf', pose && pose.keyframe_id !== undefined ? `${pose.keyframe_id} / ${pose.map_matches ?? '—'}` : '—');
    this._set('pose-age', live == null ? '—' : formatAge(now - live));
    this._set('poses', formatCount(s.poses));
  }

  _map(s) {
    this._set('keyframes', `${formatCount(s.keyframes)} / ${formatCount(s.graphKeyframes)}`);
    this._set('graph-version', s.graphVersion == null ? '—' : String(s.graphVersion));
    this._set('map-version', s.mapVersion == null ? '—' : String(s.mapVersion));
    this._set('voxels', formatCount(s.voxels));
    this._set('resolution', s.resolution == null ? '—' : `${(s.resolution * 100).toFixed(1)} cm`);
    this._set('cloud-points', formatCount(s.cloudPoints));
    const vox = this.model.voxels;
    const hasRange = Number.isFinite(vox.heightLo) && s.voxels > 0;
    // Heights shown relative to the world origin (the first camera), up positive.
    this._set('legend-lo', hasRange ? `${vox.heightLo.toFixed(1)} m` : '—');
    this._set('legend-hi', hasRange ? `${vox.heightHi.toFixed(1)} m` : '—');
  }

  // One row per process (frames in/out, dropped, rejected, age) and a row of
  // rejection reasons under it when there are any.
  _processes(s, now) {
    const names = Object.keys(s.status).sort();
    const rows = names.map((name) => {
      const st = s.status[name];
      const age = now - (this.model.statusReceived.get(name) ?? now);
      const rejected = st.rejected && typeof st.rejected === 'object' ? Object.entries(st.rejected) : [];
      const rejectedTotal = rejected.reduce((sum, [, n]) => sum + (Number(n) || 0), 0);
      return { name, st, stale: age > STALE_POSE_MS, ageText: age < 1000 ? '<1 s' : `${Math.round(age / 1000)} s`, rejected, rejectedTotal };
    });
    const key = JSON.stringify(rows.map((r) => [r.name, r.st.frames_in, r.st.frames_out, r.st.dropped, r.rejectedTotal,
      r.ageText, r.stale, r.rejected]));
    if (key === this.lastProcesses) return;
    this.lastProcesses = key;
    const body = this.el.processes.tBodies[0];
    body.replaceChildren();
    if (rows.length === 0) {
      body.append(this._row(['no status yet'], 'empty', 6));
      return;
    }
    for (const r of rows) {
      const tr = this._row([r.name, formatCount(r.st.frames_in), formatCount(r.st.frames_out),
        formatCount(r.st.dropped), formatCount(r.rejectedTotal), r.ageText], r.stale ? 'stale' : '');
      if (r.st.dropped > 0) tr.cells[3].className = 'warn';
      if (r.rejectedTotal > 0) tr.cells[4].className = 'warn';
      body.append(tr);
      if (r.rejected.length) {
        const text = 'rejected: ' + r.rejected.map(([reason, n]) => `${reason} ${formatCount(n)}`).join(', ');
        body.append(this._row([text], 'reasons', 6));
      }
    }
  }

  _row(cells, cls, colspan) {
    const tr = document.createElement('tr');
    if (cls) tr.className = cls;
    for (const text of cells) {
      const td = document.createElement('td');
      td.textContent = text;
      if (colspan) td.colSpan = colspan;
      tr.append(td);
    }
    return tr;
  }

  // Every field of the last `counters` message, in the server's order.
  _counters(s) {
    if (s.counters === this.lastCounters) return;
    this.lastCounters = s.counters;
    const dl = this.el.counters;
    dl.replaceChildren();
    if (!s.counters) return;
    for (const [k, v] of Object.entries(s.counters)) {
      if (k === 'type') continue;
      const dt = document.createElement('dt');
      dt.textContent = k.replace(/_/g, ' ');
      const dd = document.createElement('dd');
      dd.textContent = k === 'uptime_s' && Number.isFinite(v) ? `${v.toFixed(0)} s` : (typeof v === 'number' ? formatCount(v) : String(v));
      if ((k === 'map_gaps' || k === 'resyncs') && v > 0) dd.className = 'warn';
      dl.append(dt, dd);
    }
  }

  _errors(s) {
    if (s.errorCount === this.lastErrors) return;
    this.lastErrors = s.errorCount;
    this.el['errors-section'].hidden = s.errorCount === 0;
    this._set('error-count', String(s.errorCount));
    const list = this.el.errors;
    list.replaceChildren();
    for (const text of s.errors.slice(-5).reverse()) {
      const li = document.createElement('li');
      li.textContent = text;
      list.append(li);
    }
  }
}

// ---------------------------------------------------------- the connection

// The WebSocket to /ws, reconnecting with jittered exponential backoff. The
// page sends nothing; every received message goes to `onMessage`.
class Connection {
  constructor(url, state, onMessage, onStateChange) {
    this.url = url;
    this.state = state;
    this.onMessage = onMessage;
    this.onStateChange = onStateChange;
    this.attempt = 0;
    this.socket = null;
  }

  connect() {
    const ws = new WebSocket(this.url);
    ws.binaryType = 'arraybuffer';
    this.socket = ws;
    ws.onopen = () => {
      if (ws !== this.socket) return;
      this.state.connected = true;
      this.state.connection = 'live';
      this.state.connectionDetail = '';
      this.onStateChange();
    };
    ws.onmessage = (ev) => {
      if (ws !== this.socket) return;
      this.attempt = 0;  // an accepting but silent server keeps backing off
      this.onMessage(ev.data, performance.now());
    };
    ws.onclose = () => {
      if (ws !== this.socket) return;
      this.socket = null;
      this.state.connected = false;
      this._scheduleReconnect();
    };
    ws.onerror = () => {};  // a close event always follows
  }

  _scheduleReconnect() {
    const base = Math.min(RECONNECT_MAX_MS, RECONNECT_MIN_MS * 2 ** this.attempt);
    const delay = Math.round(base * (0.75 + 0.5 * Math.random()));  // jitter spreads many browsers
    this.attempt++;
    this.state.connection = 'reconnecting';
    this.state.connectionDetail = `retry in ${(delay / 1000).toFixed(1)} s (attempt ${this.attempt})`;
    this.onStateChange();
    setTimeout(() => {
      this.state.connectionDetail = `attempt ${this.attempt}…`;
      this.onStateChange();
      this.connect();
    }, delay);
  }
}

// ------------------------------------------------------------ frame loop

// Queued messages are decoded in batches, one batch per animation frame (or
// per fallback timer when frames do not come: hidden tab, no WebGL), then the
// layers upload what changed and the view renders once.
class App {
  constructor() {
    this.state = {
      connected: false,
      connection: 'connecting',
      connectionDetail: '',
      snapshotDone: false,
      hellos: 0,
      session: null,
      viewer: '',
      poses: 0,
      lastPose: null,
      frame: 'map',
      gravityAligned: false,  // the map's z is up (poses say so)
      poseRateHz: 0,
      keyframes: 0,
      graphKeyframes: 0,
      cloudPoints: 0,
      voxels: 0,
      resolution: null,
      mapVersion: null,
      graphVersion: null,
      messages: 0,
      binaryMessages: 0,
      renderedFrames: 0,
      webgl: false,
      softwareWebGL: false,
      status: {},
      counters: null,
      errors: [],
      errorCount: 0,
    };
    // The app itself rides along for debugging (non-enumerable: not in JSON).
    Object.defineProperty(this.state, 'app', { value: this, enumerable: false });
    window.rgbdViewer = this.state;
    this.model = new Model(this.state);
    this.view = new View(document.getElementById('view'), document.getElementById('view-note'), this.model);
    this.view.onChange = () => this.requestFrame();
    this.state.webgl = this.view.webgl;
    this.state.softwareWebGL = this.view.available && this.view.software;
    if (this.state.softwareWebGL) {
      document.querySelector('.hint').textContent += ` · software WebGL: at most ${1000 / SOFTWARE_FRAME_MS} frames/s`;
    }
    this.hud = new Hud(this.model);
    this.queue = [];
    this.arrivals = [];
    this.head = 0;
    this.framePending = false;
    this.delayedFrame = null;
    this.forceHud = false;
    this._bindControls();

    const wsUrl = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`;
    this.connection = new Connection(wsUrl, this.state,
      (data, t) => this.enqueue(data, t), () => this.requestFrame(true));
    this.connection.connect();
    // Ages and the pose rate change without messages; refresh the panel.
    setInterval(() => this.hud.maybeUpdate(performance.now()), 1000);
    document.addEventListener('visibilitychange', () => { this.view.dirty = true; this.requestFrame(); });
    this.hud.maybeUpdate(performance.now(), true);
  }

  enqueue(data, arrivedAt) {
    // A hidden tab gets no animation frames and throttled timers: decode at
    // once so window.rgbdViewer and the queue stay current (nothing to render).
    if (document.hidden && this.head === this.queue.length) {
      this.model.handle(data, arrivedAt);
      this.requestFrame();
      return;
    }
    this.queue.push(data);
    this.arrivals.push(arrivedAt);
    this.requestFrame();
  }

  // One frame soon: the next animation frame, or the fallback timer if the
  // browser gives none; whichever comes first runs it.
  requestFrame(hudNow = false) {
    if (hudNow) this.forceHud = true;
    if (this.framePending) return;
    this.framePending = true;
    const run = () => {
      if (!this.framePending) return;
      this.framePending = false;
      cancelAnimationFrame(raf);
      clearTimeout(timer);
      this.frame();
    };
    const raf = requestAnimationFrame(run);
    const timer = setTimeout(run, FALLBACK_FRAME_MS);
  }

  // Decodes queued messages for up to FRAME_BUDGET_MS; true if some remain.
  _drain() {
    const end = document.hidden ? Infinity : performance.now() + FRAME_BUDGET_MS;
    while (this.head < this.queue.length) {
      const i = this.head++;
      this.model.handle(this.queue[i], this.arrivals[i]);
      this.queue[i] = undefined;  // let the buffer go
      if (performance.now() > end) break;
    }
    if (this.head === this.queue.length) {
      this.queue.length = 0;
      this.arrivals.length = 0;
      this.head = 0;
      return false;
    }
    return true;
  }

  frame() {
    const more = this._drain();
    const changed = this.model.layers.some((layer) => layer.changed);
    const now = performance.now();
    const again = this.view.update(now, changed);
    this.state.renderedFrames = this.view.frames;
    this.state.webgl = this.view.webgl;
    this.hud.maybeUpdate(now, this.forceHud || !more);
    this.forceHud = false;
    if (more || again === 1) this.requestFrame();
    else if (again > 1 && !this.delayedFrame) {
      this.delayedFrame = setTimeout(() => {
        this.delayedFrame = null;
        this.requestFrame();
      }, again);
    }
  }

  _bindControls() {
    const view = this.view, m = this.model;
    const toggle = (id, fn) => {
      const input = document.getElementById(id);
      input.addEventListener('change', () => fn(input.checked));
      fn(input.checked);
    };
    toggle('show-trajectory', (on) => view.setVisible(m.trajectory.group, on));
    toggle('show-camera', (on) => view.setVisible(m.trajectory.cameraGroup, on));
    toggle('show-markers', (on) => view.setVisible(m.keyframes.markers, on));
    toggle('show-clouds', (on) => view.setVisible(m.keyframes.cloudGroup, on));
    toggle('show-voxels', (on) => view.setVisible(m.voxels.group, on));
    toggle('show-grid', (on) => view.setVisible(view.grid, on));
    toggle('follow', (on) => view.setFollow(on));
    const size = document.getElementById('point-size');
    const applySize = () => {
      m.keyframes.setPointSize(Number(size.value));
      view.requestRender();
    };
    size.addEventListener('input', applySize);
    applySize();
    document.getElementById('fit').addEventListener('click', () => view.fitAll());
  }
}

new App();
