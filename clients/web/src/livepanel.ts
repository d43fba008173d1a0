// The live view: webcam in, the avatar's 3D head out; calibrate, mirror, exaggeration, mode, shape style,
// record a take; Stop (or the session ending) puts everything back as before Start.
import type { Api } from "./api";
import { LiveSession } from "./live";
import { Recorder } from "./recorder";
import { $, el, explain, saveBlob, say } from "./ui";
import type { Viewer } from "./viewer";

const CALIBRATION_MS = 1000;

export class LivePanel {
  live: LiveSession | null = null;
  private recorder = new Recorder();
  private names: string[] = [];
  private avatarId = "";
  private strength = $<HTMLInputElement>("strength");
  private caricature = $<HTMLInputElement>("mode-caricature");
  private shapeStyle = $<HTMLSelectElement>("shape-style");

  constructor(private api: Api, private viewer: Viewer | null, private chosen: () => string | null) {
    $<HTMLButtonElement>("live-start").onclick = () => void this.start();
    $<HTMLButtonElement>("live-stop").onclick = () => this.stop("Stopped.");
    $<HTMLButtonElement>("calibrate").onclick = () => this.calibrate();
    $<HTMLButtonElement>("record").onclick = () => this.toggleRecording();
    const mirror = $<HTMLInputElement>("mirror");
    mirror.onchange = () => {
      $("webcam").classList.toggle("mirrored", mirror.checked);
      if (this.viewer) this.viewer.mirror = mirror.checked;
    };
    this.strength.oninput = () => {
      $<HTMLOutputElement>("strength-value").value = Number(this.strength.value).toFixed(2);
      this.sendControls();
    };
    this.caricature.onchange = () => this.sendControls();
    this.shapeStyle.onchange = () => this.sendControls();
  }

  private sendControls() {
    this.live?.control(Number(this.strength.value), this.caricature.checked, this.shapeStyle.value);
  }

  private async start() {
    const id = this.chosen();
    if (!id) return say("Choose a ready avatar first (or create one).", true);
    const webcam = $<HTMLVideoElement>("webcam");
    try {
      webcam.srcObject = await navigator.mediaDevices.getUserMedia({ video: { width: 640, height: 480 } });
      await webcam.play();
    } catch {
      return say("Camera permission denied or no camera.", true);
    }
    try {
      const v = this.viewer, headers = { "X-API-Key": this.api.apiKey };
      await v?.load(this.api.assetUrl(id, "caricature.glb"), headers)
        .catch(() => v.load(this.api.assetUrl(id, "regular.glb"), headers));
    } catch (e) {
      this.releaseCamera();
      return say(`Could not load the avatar: ${explain(e)}`, true);
    }
    this.avatarId = id;
    say("Connecting…");
    this.live = new LiveSession(() => this.api.liveUrl(id, location), webcam, {
      onStart: (n) => {
        this.names = n;
        this.viewer?.setNames(n);
        this.sendControls();
        this.calibrating("Live. Hold a neutral face for a second: calibrating…");
      },
      onResult: (r, verts) => {
        if (!r.lost) this.viewer?.update(verts, r.rotation, r.weights);
        this.recorder.add(r);
        this.hud();
      },
      onError: (m, fatal) => say(m, fatal),
      onEnd: (reason) => this.stop(`Live session ended: ${reason}`, true),
      onReconnecting: (n, ms) => say(`Connection lost: reconnecting (try ${n}, in ${(ms / 1000).toFixed(1)} s)…`, true),
    });
    this.sendControls();
    void this.live.start();
    this.setRunning(true);
  }

  private calibrating(message: string) {
    say(message);
    window.setTimeout(() => { if (this.live) say("Live."); }, CALIBRATION_MS);
  }

  private calibrate() {
    this.live?.calibrate();
    this.calibrating("Hold a neutral face: calibrating…");
  }

  private setRunning(running: boolean) {
    $<HTMLButtonElement>("live-start").disabled = running;
    $<HTMLButtonElement>("live-stop").disabled = !running;
    $<HTMLButtonElement>("calibrate").disabled = !running;
    $<HTMLButtonElement>("record").disabled = !running;
  }

  private hud() {
    if (!this.live) return;
    const now = performance.now();
    $("hud-fps").textContent = this.viewer ? `${this.viewer.drawn.rate(now).toFixed(1)} fps` : "no 3D view";
    $("hud-results").textContent = `${this.live.rate.rate(now).toFixed(1)} results/s`;
    $("hud-latency").textContent = `${Math.round(this.live.latency.percentile(50))} ms`;
    $("hud-dropped").textContent = `${this.live.dropped} dropped`;
  }

  private releaseCamera() {
    const webcam = $<HTMLVideoElement>("webcam");
    (webcam.srcObject as MediaStream | null)?.getTracks().forEach((t) => t.stop());
    webcam.srcObject = null;
  }

  /** Back to the state before Start: no session, camera off, counters blank, recording off. */
  stop(message: string, error = false) {
    this.live?.stop();
    this.live = null;
    if (this.recorder.recording) this.finishTake();
    this.releaseCamera();
    this.setRunning(false);
    $("hud-fps").textContent = "– fps";
    $("hud-results").textContent = "– results/s";
    $("hud-latency").textContent = "– ms";
    $("hud-dropped").textContent = "0 dropped";
    say(message, error);
  }

  private toggleRecording() {
    if (!this.recorder.recording) {
      this.recorder.begin();
      $("record").textContent = "Stop recording";
      return;
    }
    this.finishTake();
  }

  private finishTake() {
    const take = this.recorder.end(this.names);
    $("record").textContent = "Record take";
    // The take plays on the rig the live view showed at its end: caricature or regular, the slider's
    // strength, the chosen shape style.
    const avatarId = this.avatarId, rig = this.caricature.checked ? "caricature" : "regular", level = Number(this.strength.value);
    const style = this.shapeStyle.value;
    const glb = el("button", { type: "button", id: "take-glb" }, `Take animation (${take.frames.length} frames, GLB)`);
    glb.onclick = async () => {
      glb.disabled = true;
      try {
        saveBlob(await this.api.takeAnimation(avatarId, take, rig, level, style), "take.glb");
      } catch (e) {
        say(`Could not make the take's GLB: ${explain(e)}`, true);
      } finally {
        glb.disabled = false;
      }
    };
    const json = el("button", { type: "button", id: "take-json" }, `Take weights (${take.frames.length} frames, JSON)`);
    json.onclick = () => saveBlob(new Blob([JSON.stringify(take)], { type: "application/json" }), "take.json");
    $("downloads").replaceChildren(glb, json);
  }
}
