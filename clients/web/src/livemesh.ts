// The live view's lighter copy of a whole head. Software WebGL (SwiftShader, llvmpipe: every
// machine without a GPU) pays per triangle: the head's 19,500 triangles cover ~11,000 pixels of the
// 400 × 300 live canvas, so most are smaller than a pixel. The live view draws a simplified index
// over the same vertices (meshoptimizer keeps a subset of them, so follow maps, texture coordinates
// and morph targets stay valid), with the face's own vertices locked, and moves and lights only the
// vertices that index uses.
import { MeshoptSimplifier } from "meshoptimizer";

/** Simplification targets per part: the share of triangles kept, and the largest allowed
 * deviation as a share of the part's size (0.004 of a 25 cm head: 1 mm, about 0.6 pixel at the
 * live canvas's scale). Measured in headless Chromium on 2 cores, bench.live_view. */
export const LIVE_TRIANGLE_SHARE = 0.15;
export const LIVE_MAX_ERROR = 0.004;

export interface LiveIndex {
  /** The simplified triangles (indices into the part's vertices). */
  index: Uint32Array;
  /** The vertices that index uses, ascending: the ones to move and light each result. */
  used: Uint32Array;
  /** The deviation meshoptimizer reports, as a share of the part's size. */
  error: number;
}

/** A lighter index over the same vertices: index (3t) into positions (n*3); vertices with
 * locked[i] = 1 stay (the face). share / maxError as LIVE_TRIANGLE_SHARE / LIVE_MAX_ERROR.
 * Where WebAssembly cannot run, the index as it is. */
export async function liveIndex(index: Uint32Array, positions: Float32Array, locked: Uint8Array | null,
  share = LIVE_TRIANGLE_SHARE, maxError = LIVE_MAX_ERROR): Promise<LiveIndex> {
  try {
    if (!MeshoptSimplifier.supported) throw new Error("no WebAssembly");
    await MeshoptSimplifier.ready;
  } catch {  // no WebAssembly here (or a policy refuses it): the full mesh, drawn as it is
    return { index, used: usedVertices(index, positions.length / 3), error: 0 };
  }
  const target = Math.floor((index.length / 3) * share) * 3;
  // Texture coordinates are not weighed: the vertices kept carry their own, and seams (vertices
  // split by UV) are kept whole by meshoptimizer's position matching.
  const [simplified, error] = MeshoptSimplifier.simplifyWithAttributes(
    index, positions, 3, new Float32Array(0), 0, [], locked, target, maxError, []);
  return { index: simplified, used: usedVertices(simplified, positions.length / 3), error };
}

/** The distinct vertices (ascending) of an index over n vertices. */
export function usedVertices(index: ArrayLike<number>, n: number): Uint32Array {
  const seen = new Uint8Array(n);
  let count = 0;
  for (let i = 0; i < index.length; i++) {
    if (!seen[index[i]]) {
      seen[index[i]] = 1;
      count++;
    }
  }
  const out = new Uint32Array(count);
  for (let i = 0, k = 0; i < n; i++) if (seen[i]) out[k++] = i;
  return out;
}

/** Vertex normals of an indexed mesh, area-weighted, with no allocation per call. Vertices that
 * share a group (the model vertex a GLB vertex was split from at a texture seam) share one normal,
 * so seams do not show in the lighting. */
export class VertexNormals {
  private sum: Float32Array;

  /** group: (n) each vertex's group id (0..), e.g. the GLB's sourceVertex. */
  constructor(private group: Int32Array) {
    let most = 0;
    for (let i = 0; i < group.length; i++) most = Math.max(most, group[i]);
    this.sum = new Float32Array((most + 1) * 3);
  }

  /** Writes unit normals of the vertices `used` into out (n*3) from positions (n*3) and index (3t);
   * other vertices' normals are left as they are. */
  compute(positions: ArrayLike<number>, index: ArrayLike<number>, used: ArrayLike<number>, out: Float32Array) {
    const sum = this.sum, g = this.group;
    for (let i = 0; i < used.length; i++) {
      const s = g[used[i]] * 3;
      sum[s] = 0;
      sum[s + 1] = 0;
      sum[s + 2] = 0;
    }
    for (let t = 0; t < index.length; t += 3) {
      const a = index[t] * 3, b = index[t + 1] * 3, c = index[t + 2] * 3;
      const ux = positions[b] - positions[a], uy = positions[b + 1] - positions[a + 1], uz = positions[b + 2] - positions[a + 2];
      const vx = positions[c] - positions[a], vy = positions[c + 1] - positions[a + 1], vz = positions[c + 2] - positions[a + 2];
      // The cross product's length is twice the triangle's area: larger triangles weigh more.
      const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
      const sa = g[a / 3] * 3, sb = g[b / 3] * 3, sc = g[c / 3] * 3;
      sum[sa] += nx; sum[sa + 1] += ny; sum[sa + 2] += nz;
      sum[sb] += nx; sum[sb + 1] += ny; sum[sb + 2] += nz;
      sum[sc] += nx; sum[sc + 1] += ny; sum[sc + 2] += nz;
    }
    for (let i = 0; i < used.length; i++) {
      const v = used[i], s = g[v] * 3;
      const x = sum[s], y = sum[s + 1], z = sum[s + 2];
      const inv = 1 / (Math.hypot(x, y, z) || 1);
      out[v * 3] = x * inv;
      out[v * 3 + 1] = y * inv;
      out[v * 3 + 2] = z * inv;
    }
  }
}

/** The live view's lights, in linear RGB times intensity, directions unit and in world space:
 * a hemisphere light (sky above `up`, ground below) and a directional light towards `direction`. */
export interface VertexLights {
  sky: [number, number, number];
  ground: [number, number, number];
  up: [number, number, number];
  direct: [number, number, number];
  direction: [number, number, number];
}

/** Per-vertex Lambert lighting (Gouraud): writes into out (n*3, linear RGB) what three.js'
 * MeshLambertMaterial reflects from a white surface under `lights`, (hemisphere + directional
 * irradiance) / π, for the vertices `used`, from their normals (n*3) in the mesh's frame turned
 * into the world by `rotation` (3 × 3, column-major, as THREE.Matrix3.elements). */
export function vertexLight(normals: ArrayLike<number>, used: ArrayLike<number>, rotation: ArrayLike<number>,
  lights: VertexLights, out: Float32Array) {
  const r = rotation, { sky, ground, up, direct, direction: d } = lights;
  for (let i = 0; i < used.length; i++) {
    const v = used[i] * 3;
    const x = normals[v], y = normals[v + 1], z = normals[v + 2];
    const wx = r[0] * x + r[3] * y + r[6] * z, wy = r[1] * x + r[4] * y + r[7] * z, wz = r[2] * x + r[5] * y + r[8] * z;
    const sky_w = 0.5 * (wx * up[0] + wy * up[1] + wz * up[2]) + 0.5;
    const lit = Math.max(0, wx * d[0] + wy * d[1] + wz * d[2]);
    for (let c = 0; c < 3; c++) out[v + c] = (ground[c] + (sky[c] - ground[c]) * sky_w + direct[c] * lit) / Math.PI;
  }
}
