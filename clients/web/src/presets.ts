// Expression presets for the 3D preview: ARKit blendshape weights, matched to a GLB's target
// names whichever spelling it uses (eyeBlink_L as in the builtin pack, or ARKit's eyeBlinkLeft).

export type PresetName = "neutral" | "smile" | "surprise" | "wink" | "jawOpen";

export const PRESETS: Record<PresetName, Record<string, number>> = {
  neutral: {},
  smile: { mouthSmile_L: 1, mouthSmile_R: 1, cheekSquint_L: 0.4, cheekSquint_R: 0.4 },
  surprise: { browInnerUp: 1, browOuterUp_L: 1, browOuterUp_R: 1, eyeWide_L: 0.8, eyeWide_R: 0.8, jawOpen: 0.35 },
  // the subject's left eye, as every left/right in this project (docs/conventions.md)
  wink: { eyeBlink_L: 1, cheekSquint_L: 0.5, mouthSmile_L: 0.3 },
  jawOpen: { jawOpen: 1 },
};

/** One spelling for both conventions: "eyeBlinkLeft" and "eyeBlink_L" -> "eyeblink_l". */
export function canonicalName(name: string): string {
  return name.replace(/Left$/, "_L").replace(/Right$/, "_R").toLowerCase();
}

/** Weights (one per target, in `targetNames` order) for a preset; names the rig lacks are skipped. */
export function presetWeights(preset: PresetName, targetNames: string[]): number[] {
  const wanted = new Map(Object.entries(PRESETS[preset]).map(([k, v]) => [canonicalName(k), v]));
  return targetNames.map((n) => wanted.get(canonicalName(n)) ?? 0);
}
