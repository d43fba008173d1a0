// Records a live take: per-frame weights and head pose, in the one take format (take_format.ts,
// generated from magicmirror/formats/take.py) that `magicmirror track --out` writes and
// POST /v1/avatars/{id}/animation reads. `names` are SessionStart's: Apple's 52 ARKit names.
import { toNumber, type LiveResult } from "./proto";
import { TAKE_FORMAT, TAKE_UNITS, TAKE_VERSION, type Take, type TakeFrame } from "./take_format";

export type { Take, TakeFrame };

const round = (x: number, digits: number) => Number(x.toFixed(digits));

export class Recorder {
  recording = false;
  private frames: TakeFrame[] = [];
  private t0: number | null = null;

  begin() {
    this.recording = true;
    this.frames = [];
    this.t0 = null;
  }

  add(r: LiveResult) {
    if (!this.recording) return;
    const t = toNumber(r.captureTsMs);
    if (this.t0 === null) this.t0 = t;
    const time = round((t - this.t0) / 1000, 4);
    const last = this.frames[this.frames.length - 1];
    if (last && time <= last.time) return; // a result for an older capture: the take moves forward only
    const rot = Array.from(r.rotation ?? []);
    const tracked = !r.lost && rot.length === 9;
    this.frames.push({
      index: this.frames.length, time, lost: !tracked,
      weights: tracked ? Array.from(r.weights ?? [], (w) => round(Math.min(1, Math.max(0, w)), 4)) : null,
      pose: tracked
        ? { rotation: [rot.slice(0, 3), rot.slice(3, 6), rot.slice(6, 9)].map((row) => row.map((x) => round(x, 6))),
            translation: Array.from(r.translation ?? [], (x) => round(x, 4)) }
        : null,
    });
  }

  end(names: string[]): Take {
    this.recording = false;
    const f = this.frames;
    const span = f.length > 1 ? f[f.length - 1].time - f[0].time : 0;
    return {
      format: TAKE_FORMAT, version: TAKE_VERSION, fps: span > 0 ? round((f.length - 1) / span, 3) : 30,
      names, units: TAKE_UNITS, frames: f,
    };
  }
}
