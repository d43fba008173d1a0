// The whole head from the face alone: every GLB vertex follows a few face vertices (the avatar's
// follow map, mesh.extras.followIndex / followWeight written by magicmirror.avatar.head_assets),
// so the live wire carries only the face's vertices. p = rest + sum_k w_k (face[j_k] - restFace[j_k]).

export interface FollowMap {
  k: number;
  index: Int32Array;
  weight: Float32Array;
  nFace: number;
}

export interface FollowExtras {
  followK?: number;
  followIndex?: number[];
  followWeight?: number[];
  followFaceCount?: number;
  sourceVertex?: number[];
  targetNames?: string[];
}

/** The mesh's follow map, or null for a GLB without one (a face-only avatar). */
export function followMap(extras: FollowExtras): FollowMap | null {
  const { followK, followIndex, followWeight, followFaceCount } = extras;
  if (!followK || !followIndex || !followWeight || !followFaceCount) return null;
  return { k: followK, index: Int32Array.from(followIndex), weight: Float32Array.from(followWeight), nFace: followFaceCount };
}

/** The face's rest positions (nFace*3, the GLB's units) from the head mesh: vertex i copies
 * face vertex sourceVertex[i] where that is below nFace. */
export function restFace(positions: ArrayLike<number>, sourceVertex: ArrayLike<number>, nFace: number): Float32Array {
  const out = new Float32Array(nFace * 3);
  for (let i = 0; i < sourceVertex.length; i++) {
    const s = sourceVertex[i];
    if (s < nFace) {
      out[s * 3] = positions[i * 3];
      out[s * 3 + 1] = positions[i * 3 + 1];
      out[s * 3 + 2] = positions[i * 3 + 2];
    }
  }
  return out;
}

/** Writes the followed positions into out (n*3): rest + the weighted face displacements, with
 * face (nFace*3, centimetres, the live wire's unit) scaled by cmToUnit into rest's units. With
 * `only` (vertex indices), just those vertices are written (the ones a live index draws). */
export function applyFollow(out: Float32Array, rest: ArrayLike<number>, map: FollowMap, face: ArrayLike<number>,
  faceRest: ArrayLike<number>, cmToUnit: number, only: ArrayLike<number> | null = null) {
  const { k, index, weight } = map;
  if (face.length < map.nFace * 3) return;
  const n = only ? only.length : out.length / 3;
  for (let m = 0; m < n; m++) {
    const i = only ? only[m] : m;
    let dx = 0, dy = 0, dz = 0;
    for (let c = 0; c < k; c++) {
      const w = weight[i * k + c];
      if (w === 0) continue;
      const j = index[i * k + c] * 3;
      dx += w * (face[j] * cmToUnit - faceRest[j]);
      dy += w * (face[j + 1] * cmToUnit - faceRest[j + 1]);
      dz += w * (face[j + 2] * cmToUnit - faceRest[j + 2]);
    }
    out[i * 3] = rest[i * 3] + dx;
    out[i * 3 + 1] = rest[i * 3 + 1] + dy;
    out[i * 3 + 2] = rest[i * 3 + 2] + dz;
  }
}

/** Morph influences of a part's gaze targets (eyeLook*) from the live weights by name; other
 * targets stay 0 (the follow map already moves the part with the face). */
export function gazeInfluences(targetNames: string[], names: string[], weights: ArrayLike<number>): number[] {
  const at = new Map(names.map((n, i) => [n, i] as [string, number]));
  return targetNames.map((t) => {
    const i = at.get(t);
    return t.startsWith("eyeLook") && i !== undefined && i < weights.length ? weights[i] : 0;
  });
}
