// Offline video: upload (with progress), the job's progress, then the result playing beside the
// source video, and a download for every output the job wrote.
import type { Api } from "./api";
import { $, el, explain, saveBlob } from "./ui";

export class VideoPanel {
  private sourceUrl: string | null = null;
  private resultUrl: string | null = null;

  constructor(private api: Api, private chosen: () => string | null) {
    $<HTMLButtonElement>("video-submit").onclick = () => void this.submit();
  }

  private async submit() {
    const file = $<HTMLInputElement>("video-input").files?.[0];
    const id = this.chosen();
    const stage = $("video-stage"), upload = $<HTMLProgressElement>("video-upload"), bar = $<HTMLProgressElement>("video-progress");
    stage.classList.remove("error");
    if (!id) return this.fail("Choose a ready avatar first.");
    if (!file) return this.fail("Choose a video file.");
    const submit = $<HTMLButtonElement>("video-submit");
    submit.disabled = true;
    stage.dataset.state = "running";
    $("video-pair").hidden = true;
    $("video-downloads").replaceChildren();
    try {
      upload.hidden = false;
      upload.value = 0;
      const { job_id } = await this.api.submitVideo(id, file, (f) => {
        upload.value = f;
        stage.textContent = `Uploading: ${Math.round(f * 100)} %`;
      });
      upload.value = 1;
      bar.hidden = false;
      const job = await this.api.waitForJob(job_id, (j) => {
        bar.value = j.progress;
        stage.textContent = j.state === "queued" ? "Queued: waiting for a worker…" : `${j.stage}: ${Math.round(j.progress * 100)} %`;
      });
      await this.show(file, job_id, job.assets ?? []);
      stage.textContent = "Done: the caricature plays beside your video.";
      stage.dataset.state = "done";
    } catch (e) {
      this.fail(explain(e));
    } finally {
      submit.disabled = false;
    }
  }

  private fail(message: string) {
    const stage = $("video-stage");
    stage.textContent = message;
    stage.classList.add("error");
    stage.dataset.state = "failed";
  }

  private async show(file: File, jobId: string, assets: string[]) {
    for (const url of [this.sourceUrl, this.resultUrl]) if (url) URL.revokeObjectURL(url);
    const source = $<HTMLVideoElement>("video-source"), result = $<HTMLVideoElement>("video-result");
    this.sourceUrl = URL.createObjectURL(file);
    source.src = this.sourceUrl;
    const preview = assets.find((a) => a === "preview.mp4" || a === "preview.webm");
    if (preview) {
      this.resultUrl = URL.createObjectURL(await this.api.asset(this.api.jobAssetPath(jobId, preview)));
      result.src = this.resultUrl;
    }
    $("video-pair").hidden = false;
    // Both play together: the result is the source with the caricature beside it, frame for frame.
    void source.play().catch(() => undefined);
    void result.play().catch(() => undefined);
    $("video-downloads").replaceChildren(...assets.map((name) => {
      const b = el("button", { type: "button", className: "link" }, `Download ${name}`);
      b.onclick = async () => {
        try {
          saveBlob(await this.api.asset(this.api.jobAssetPath(jobId, name)), name);
        } catch (e) {
          this.fail(explain(e));
        }
      };
      return b;
    }));
  }
}
