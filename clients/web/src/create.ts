// Creating an avatar: photos dropped or chosen (each checked by the server), or a guided webcam
// capture (a pose guide per view, automatic when the pose matches, or a manual capture button);
// the build's stages as they pass.
import type { Api, Job, Limits } from "./api";
import { poseMatches, VIEW_TARGETS, type ViewTarget } from "./guidance";
import { $, el, explain, say } from "./ui";

export class CreatePanel {
  private photos: File[] = [];
  limits: Pick<Limits, "min_photos" | "max_photos"> = { min_photos: 2, max_photos: 12 };
  private captureAction: "now" | "skip" | "done" | null = null;

  constructor(private api: Api, private onBuilt: (avatarId: string) => Promise<void>) {
    const drop = $<HTMLButtonElement>("drop-zone"), input = $<HTMLInputElement>("photo-input");
    drop.onclick = () => input.click();
    drop.ondragover = (ev) => { ev.preventDefault(); drop.classList.add("over"); };
    drop.ondragleave = () => drop.classList.remove("over");
    drop.ondrop = (ev) => {
      ev.preventDefault();
      drop.classList.remove("over");
      this.add(ev.dataTransfer?.files ?? []);
    };
    input.onchange = () => { this.add(input.files ?? []); input.value = ""; };
    $<HTMLButtonElement>("capture-start").onclick = () => void this.capture();
    $<HTMLButtonElement>("capture-now").onclick = () => { this.captureAction = "now"; };
    $<HTMLButtonElement>("capture-skip").onclick = () => { this.captureAction = "skip"; };
    $<HTMLButtonElement>("capture-done").onclick = () => { this.captureAction = "done"; };
    $<HTMLButtonElement>("create-submit").onclick = () => void this.build();
    this.showLimits();
  }

  setLimits(limits: Limits) {
    this.limits = limits;
    this.showLimits();
  }

  private showLimits() {
    const { min_photos: lo, max_photos: hi } = this.limits;
    $("drop-zone").textContent = `Drop ${lo}–${hi} photos of your face here, or choose files`;
    this.updateSubmit();
  }

  private updateSubmit() {
    const n = this.photos.length, { min_photos: lo } = this.limits;
    const btn = $<HTMLButtonElement>("create-submit");
    btn.disabled = n < lo;
    btn.textContent = n < lo ? `Build avatar (${n} of at least ${lo} photos)` : `Build avatar from ${n} photos`;
  }

  add(files: Iterable<File>) {
    for (const f of files) {
      if (this.photos.length >= this.limits.max_photos) {
        say(`At most ${this.limits.max_photos} photos: remove one to add another.`, true);
        break;
      }
      this.photos.push(f);
      this.renderPhoto(f);
    }
    this.updateSubmit();
  }

  private renderPhoto(file: File) {
    const index = this.photos.length;
    const img = el("img", { src: URL.createObjectURL(file), alt: `Photo ${index}: ${file.name}` });
    const note = el("div", { className: "check" }, "checking…");
    const remove = el("button", { type: "button", className: "quiet" }, "Remove");
    remove.setAttribute("aria-label", `Remove photo ${index}`);
    const li = el("li", {}, img, note, remove);
    remove.onclick = () => {
      this.photos.splice(this.photos.indexOf(file), 1);
      li.remove();
      this.updateSubmit();
    };
    $<HTMLUListElement>("photo-list").append(li);
    this.api.checkPhoto(file).then((c) => {
      note.textContent = c.face_found ? `face found, yaw ${Math.round(c.yaw_deg ?? 0)}°` : `Photo ${index}: ${c.message || "no face found"}`;
      note.classList.toggle("bad", !c.face_found);
    }, (e) => {
      note.textContent = `Photo ${index}: ${explain(e)}`;
      note.classList.add("bad");
    });
  }

  private async capture() {
    const video = $<HTMLVideoElement>("capture-video"), guide = $("capture-guide");
    let stream: MediaStream;
    try {
      stream = await navigator.mediaDevices.getUserMedia({ video: { width: 1280, height: 720 } });
    } catch {
      return say("Camera permission denied or no camera: allow the camera, or drop photos instead.", true);
    }
    video.srcObject = stream;
    $("capture").hidden = false;
    $<HTMLButtonElement>("capture-start").disabled = true;
    await video.play();
    this.captureAction = null;
    try {
      for (const target of VIEW_TARGETS) {
        showGuide(target);
        guide.textContent = `${target.prompt}. It is taken when your head is there, or press “Capture now”.`;
        if (await this.captureView(video, target) === "done") break;
      }
    } finally {
      guide.textContent = `Capture finished: ${this.photos.length} photos.`;
      stream.getTracks().forEach((t) => t.stop());
      $("capture").hidden = true;
      $<HTMLButtonElement>("capture-start").disabled = false;
      $<HTMLButtonElement>("capture-start").focus();
    }
  }

  /** Waits until the pose matches (checked on the server every 0.4 s) or a button is pressed. */
  private async captureView(video: HTMLVideoElement, target: ViewTarget): Promise<"taken" | "skip" | "done"> {
    for (;;) {
      await new Promise((r) => setTimeout(r, 400));
      const action = this.captureAction;
      this.captureAction = null;
      if (action === "skip" || action === "done") return action;
      const shot = await grab(video, `${target.name}.jpg`);
      if (action === "now") {
        this.add([shot]);
        return "taken";
      }
      try {
        const c = await this.api.checkPhoto(shot);
        if (c.face_found && poseMatches(target, c.yaw_deg ?? 99, c.pitch_deg ?? 99, 12)) {
          this.add([shot]);
          return "taken";
        }
      } catch (e) {
        $("capture-guide").textContent = explain(e);
      }
    }
  }

  private async build() {
    const bar = $<HTMLProgressElement>("job-progress"), stage = $("job-stage"), stages = $<HTMLOListElement>("job-stages");
    const ref = $<HTMLInputElement>("style-ref").files?.[0] ?? null;
    const submit = $<HTMLButtonElement>("create-submit");
    submit.disabled = true;
    stage.classList.remove("error");
    stages.replaceChildren();
    $("build").hidden = false;
    try {
      const { avatar_id, job_id } = await this.api.createAvatar(this.photos, { style: $<HTMLSelectElement>("style").value, reference: ref });
      stage.textContent = "Queued: waiting for a worker…";
      await this.api.waitForJob(job_id, (j) => showStage(j, bar, stages, stage));
      for (const li of stages.children) li.classList.replace("now", "done");
      bar.value = 1;
      stage.textContent = "Avatar ready.";
      this.photos = [];
      $<HTMLUListElement>("photo-list").replaceChildren();
      await this.onBuilt(avatar_id);
    } catch (e) {
      stage.textContent = `The build failed: ${explain(e)}`;
      stage.classList.add("error");
    } finally {
      this.updateSubmit();
    }
  }
}

function showStage(j: Job, bar: HTMLProgressElement, stages: HTMLOListElement, stage: HTMLElement) {
  bar.value = j.progress;
  if (j.state !== "running" || !j.stage) return;
  const last = stages.lastElementChild as HTMLLIElement | null;
  if (last?.dataset.stage !== j.stage) {
    last?.classList.replace("now", "done");
    const li = el("li", { className: "now" }, j.stage);
    li.dataset.stage = j.stage;
    stages.append(li);
  }
  stage.textContent = `${j.stage}: ${Math.round(j.progress * 100)} % of the build`;
}

/** Points the pose guide's arrow the way the head should turn (as seen in the mirrored picture). */
function showGuide(target: ViewTarget) {
  const dx = -Math.sign(target.yaw) * 14, dy = -Math.sign(target.pitch) * 12;
  $("pose-arrow").setAttribute("d", dx || dy ? `M50 37 l${dx} ${dy}` : "M50 37 l0 0");
  $("pose-guide").classList.toggle("front", !dx && !dy);
}

async function grab(video: HTMLVideoElement, name: string): Promise<File> {
  const c = document.createElement("canvas");
  c.width = video.videoWidth;
  c.height = video.videoHeight;
  c.getContext("2d")!.drawImage(video, 0, 0);
  const blob = await new Promise<Blob>((r) => c.toBlob((b) => r(b!), "image/jpeg", 0.92));
  return new File([blob], name, { type: "image/jpeg" });
}
