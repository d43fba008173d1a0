import { describe, expect, it } from "vitest";
import { create } from "@bufbuild/protobuf";
import { LiveResultSchema } from "../src/gen/magicmirror/v1/live_pb";
import type { LiveResult } from "../src/proto";
import { Recorder } from "../src/recorder";

const FRONTAL = [1, 0, 0, 0, -1, 0, 0, 0, -1];

function result(seq: number, ts: number, lost = false, weights = [0.25, 1.2]): LiveResult {
  return create(LiveResultSchema, {
    seq, lost, rotation: lost ? [] : FRONTAL, translation: lost ? [] : [0, 0, 50], weights: lost ? [] : weights,
    vertexEncoding: 1, captureTsMs: BigInt(ts), mode: 2,
  });
}

describe("Recorder", () => {
  it("writes the track --out schema: seconds from the first frame, 3×3 rotations, null when lost", () => {
    const rec = new Recorder();
    rec.add(result(1, 1000)); // not recording yet
    rec.begin();
    rec.add(result(2, 5000));
    rec.add(result(3, 5033, true));
    rec.add(result(4, 5066));
    const take = rec.end(["jawOpen", "eyeBlinkLeft"]);
    expect(take.names).toEqual(["jawOpen", "eyeBlinkLeft"]);
    expect(take).toMatchObject({ format: "magicmirror.take", version: 1 });
    expect(take.units.translation).toContain("cm");
    expect(take.frames.map((f) => f.time)).toEqual([0, 0.033, 0.066]);
    expect(take.frames.map((f) => f.index)).toEqual([0, 1, 2]);
    expect(take.frames[0].pose?.rotation).toEqual([[1, 0, 0], [0, -1, 0], [0, 0, -1]]);
    expect(take.frames[0].weights).toEqual([0.25, 1]); // weights are clamped to [0, 1]
    expect(take.frames[1]).toMatchObject({ lost: true, weights: null, pose: null });
    expect(take.fps).toBeCloseTo(30.3, 1);
    expect(rec.recording).toBe(false);
  });

  it("keeps times strictly increasing when results arrive out of order", () => {
    const rec = new Recorder();
    rec.begin();
    rec.add(result(1, 100));
    rec.add(result(3, 166));
    rec.add(result(2, 133)); // older capture after a newer one: left out
    rec.add(result(4, 166)); // same capture time: left out
    expect(rec.end(["a", "b"]).frames.map((f) => f.time)).toEqual([0, 0.066]);
  });
});
