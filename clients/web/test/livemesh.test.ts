import { describe, expect, it } from "vitest";
import { applyFollow, followMap } from "../src/follow";
import { liveIndex, usedVertices, VertexNormals, vertexLight } from "../src/livemesh";

/** A unit sphere as a latitude-longitude grid: (positions n*3, index 3t), rings × segments. */
function sphere(rings: number, segments: number): { positions: Float32Array; index: Uint32Array } {
  const p: number[] = [], t: number[] = [];
  for (let r = 0; r <= rings; r++) {
    const theta = (Math.PI * r) / rings;
    for (let s = 0; s < segments; s++) {
      const phi = (2 * Math.PI * s) / segments;
      p.push(Math.sin(theta) * Math.cos(phi), Math.cos(theta), Math.sin(theta) * Math.sin(phi));
    }
  }
  for (let r = 0; r < rings; r++) {
    for (let s = 0; s < segments; s++) {
      const a = r * segments + s, b = r * segments + ((s + 1) % segments);
      const c = a + segments, d = b + segments;
      if (r > 0) t.push(a, b, c);
      if (r < rings - 1) t.push(b, d, c);
    }
  }
  return { positions: Float32Array.from(p), index: Uint32Array.from(t) };
}

describe("live index", () => {
  it("keeps a subset of the vertices, the locked ones all, and about the asked share of triangles", async () => {
    const { positions, index } = sphere(40, 60);
    const n = positions.length / 3;
    const locked = new Uint8Array(n);
    for (let i = 0; i < n; i++) if (positions[i * 3 + 2] > 0.8) locked[i] = 1;  // a cap, like the face
    const live = await liveIndex(index, positions, locked, 0.15, 0.01);
    const triangles = live.index.length / 3;
    expect(triangles).toBeLessThan(0.3 * (index.length / 3));
    expect(triangles).toBeGreaterThan(0.05 * (index.length / 3));
    expect(live.error).toBeLessThanOrEqual(0.01);
    const used = new Set(live.index);
    for (let i = 0; i < n; i++) if (locked[i]) expect(used.has(i)).toBe(true);
    expect(Array.from(live.used)).toEqual([...used].sort((a, b) => a - b));
    // Still a sphere: every kept triangle's centroid lies near the unit sphere (chords sag inward).
    for (let t = 0; t < live.index.length; t += 3) {
      let cx = 0, cy = 0, cz = 0;
      for (let c = 0; c < 3; c++) {
        const v = live.index[t + c] * 3;
        cx += positions[v] / 3; cy += positions[v + 1] / 3; cz += positions[v + 2] / 3;
      }
      expect(Math.hypot(cx, cy, cz)).toBeGreaterThan(0.85);
    }
  });

  it("lists the distinct vertices of an index in order", () => {
    expect(Array.from(usedVertices([4, 1, 1, 3, 4, 0], 6))).toEqual([0, 1, 3, 4]);
    expect(usedVertices([], 3).length).toBe(0);
  });
});

describe("vertex normals", () => {
  it("match the normalized area-weighted sum of face normals (naive reference)", () => {
    const { positions, index } = sphere(8, 12);
    const n = positions.length / 3;
    const out = new Float32Array(n * 3);
    new VertexNormals(Int32Array.from({ length: n }, (_, i) => i)).compute(positions, index, usedVertices(index, n), out);
    const ref = new Float64Array(n * 3);
    for (let t = 0; t < index.length; t += 3) {
      const [a, b, c] = [index[t], index[t + 1], index[t + 2]].map((v) => [0, 1, 2].map((k) => positions[v * 3 + k]));
      const u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]], w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
      const cross = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
      for (const v of [index[t], index[t + 1], index[t + 2]]) for (let k = 0; k < 3; k++) ref[v * 3 + k] += cross[k];
    }
    for (let v = 0; v < n; v++) {
      const len = Math.hypot(ref[v * 3], ref[v * 3 + 1], ref[v * 3 + 2]);
      for (let k = 0; k < 3; k++) expect(out[v * 3 + k]).toBeCloseTo(ref[v * 3 + k] / len, 5);
      // On a sphere the normal points outward, along the position.
      const p = [0, 1, 2].map((k) => positions[v * 3 + k]);
      expect(out[v * 3] * p[0] + out[v * 3 + 1] * p[1] + out[v * 3 + 2] * p[2]).toBeGreaterThan(0.95);
    }
  });

  it("give the copies of a vertex split at a seam one normal, and leave unused vertices alone", () => {
    // Two triangles folded along the edge 1-2; vertex 2 is split into 2 and 4 (a texture seam).
    const positions = Float32Array.from([0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 1, 0, 1, 0, 5, 5, 5]);
    const index = Uint32Array.from([0, 1, 2, 1, 3, 4]);
    const out = new Float32Array(18).fill(7);
    new VertexNormals(Int32Array.from([0, 1, 2, 3, 2, 5])).compute(positions, index, usedVertices(index, 6), out);
    expect(Array.from(out.slice(6, 9))).toEqual(Array.from(out.slice(12, 15)));
    expect(Math.hypot(out[6], out[7], out[8])).toBeCloseTo(1, 6);
    expect(Array.from(out.slice(15, 18))).toEqual([7, 7, 7]);  // vertex 5 is in no triangle
  });
});

describe("follow on a subset", () => {
  it("writes only the listed vertices, the same as the full pass does", () => {
    const map = followMap({ followK: 1, followIndex: [0, 0, 0], followWeight: [1, 0.5, 1], followFaceCount: 1 })!;
    const rest = Float32Array.from([0, 0, 0, 1, 0, 0, 2, 0, 0]);
    const full = new Float32Array(9), part = new Float32Array(9).fill(-1);
    applyFollow(full, rest, map, [0, 2, 0], [0, 0, 0], 1);
    applyFollow(part, rest, map, [0, 2, 0], [0, 0, 0], 1, [1]);
    expect(Array.from(part.slice(3, 6))).toEqual(Array.from(full.slice(3, 6)));
    expect(full[4]).toBeCloseTo(1, 6);
    expect(Array.from(part.slice(0, 3))).toEqual([-1, -1, -1]);
  });
});

describe("vertex light", () => {
  const lights = { sky: [2, 2, 2] as [number, number, number], ground: [0.1, 0.1, 0.1] as [number, number, number],
    up: [0, 1, 0] as [number, number, number], direct: [1.5, 1.5, 1.5] as [number, number, number],
    direction: [0, 0, 1] as [number, number, number] };
  const identity = [1, 0, 0, 0, 1, 0, 0, 0, 1];

  it("is (hemisphere + directional irradiance) / π, as three.js' Lambert reflects from white", () => {
    const normals = Float32Array.from([0, 0, 1, 0, 1, 0, 0, -1, 0, 0, 0, -1]);
    const out = new Float32Array(12);
    vertexLight(normals, [0, 1, 2, 3], identity, lights, out);
    expect(out[0]).toBeCloseTo((0.5 * (2 + 0.1) + 1.5) / Math.PI, 6);  // facing the light, half sky
    expect(out[3]).toBeCloseTo(2 / Math.PI, 6);                         // up: all sky, no direct light
    expect(out[6]).toBeCloseTo(0.1 / Math.PI, 6);                       // down: ground only
    expect(out[9]).toBeCloseTo(0.5 * (2 + 0.1) / Math.PI, 6);           // facing away: no direct light
  });

  it("turns the normals into the world first, and writes only the used vertices", () => {
    // A turn of 90° about x (column-major): the mesh's +y normal points to the world's +z, at the light.
    const turn = [1, 0, 0, 0, 0, 1, 0, -1, 0];
    const out = new Float32Array(6).fill(9);
    vertexLight(Float32Array.from([0, 1, 0, 0, 1, 0]), [0], turn, lights, out);
    expect(out[0]).toBeCloseTo((0.5 * (2 + 0.1) + 1.5) / Math.PI, 6);
    expect(Array.from(out.slice(3))).toEqual([9, 9, 9]);
  });
});
