// The Firefox smoke test's driver: Debian's Firefox ESR over WebDriver BiDi (puppeteer-core; no
// geckodriver, no Playwright build). Opens the signed-in link, builds an avatar from photos
// through the page, checks the 3D preview draws, runs a live session on Firefox's fake camera,
// translates a video (env VIDEO) and checks the page can play it, and writes what it saw as JSON.
// Usage: VIDEO=clip.mp4 node smoke.mjs URL KEY OUT.json PHOTO...   (headless unless DISPLAY is set)
import { writeFileSync } from "node:fs";
import puppeteer from "puppeteer-core";

const [url, key, out, ...photos] = process.argv.slice(2);
const seen = { errors: [], console: [] };
const save = () => writeFileSync(out, JSON.stringify(seen, null, 1) + "\n");
const text = (page, sel) => page.$eval(sel, (e) => e.textContent ?? "");
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const browser = await puppeteer.launch({
  browser: "firefox",
  executablePath: process.env.FIREFOX ?? "/usr/bin/firefox-esr",
  headless: !process.env.DISPLAY,
  extraPrefsFirefox: {
    "media.navigator.streams.fake": true, // a generated test picture as the camera (no face in it)
    "media.navigator.permission.disabled": true,
    "webgl.force-enabled": true,
  },
});
try {
  seen.browser = await browser.version();
  seen.headless = !process.env.DISPLAY;
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 900 });
  page.on("pageerror", (e) => seen.errors.push(String(e?.message ?? e)));
  page.on("console", (m) => { if (m.type() === "error") seen.console.push(m.text()); });
  await page.goto(`${url}/#key=${encodeURIComponent(key)}`);
  await page.waitForFunction(() => document.querySelector("#status")?.textContent?.includes("avatar"), { timeout: 30_000 });
  seen.status_before = await text(page, "#status");
  seen.webgl = await page.evaluate(() => window.mm.viewer?.glRenderer ?? null);

  const input = await page.$("#photo-input");
  await input.uploadFile(...photos);
  await page.waitForFunction((n) => {
    const notes = [...document.querySelectorAll("#photo-list .check")];
    return notes.length === n && notes.every((d) => d.textContent !== "checking…");
  }, { timeout: 60_000 }, photos.length);
  seen.photo_checks = await page.$$eval("#photo-list .check", (ds) => ds.map((d) => d.textContent));
  await page.click("#create-submit");
  await page.waitForFunction(() => /Avatar ready\.|failed|error/i.test(document.querySelector("#job-stage")?.textContent ?? ""),
                             { timeout: 300_000 });
  seen.job_stage = await text(page, "#job-stage");
  await page.waitForFunction(() => document.querySelector("#gallery .card.ready"), { timeout: 20_000 });
  seen.avatars = await page.$$eval("#gallery .card .state", (ls) => ls.map((l) => l.textContent));
  await page.waitForFunction(() => (window.mm.preview?.renders ?? 0) > 0, { timeout: 30_000 });
  seen.preview_renders = await page.evaluate(() => window.mm.preview.renders);
  await page.click("#live-start");
  await page.waitForFunction(() => (window.mm.live?.results ?? 0) > 0, { timeout: 60_000 });
  const count = () => page.evaluate(() => [window.mm.live.results, window.mm.viewer?.renders ?? 0, performance.now()]);
  const [n0, d0, t0] = await count();
  await sleep(5000);
  const [n1, d1, t1] = await count();
  seen.results_per_s = (n1 - n0) / ((t1 - t0) / 1000);
  seen.frames_drawn_per_s = (d1 - d0) / ((t1 - t0) / 1000);
  seen.status_live = await text(page, "#status");
  seen.hud = await text(page, "#hud");
  await page.screenshot({ path: out.replace(/\.json$/, ".png"), fullPage: true });
  await page.click("#live-stop");
  seen.status_stopped = await text(page, "#status");

  if (process.env.VIDEO) {
    const video = await page.$("#video-input");
    await video.uploadFile(process.env.VIDEO);
    await page.click("#video-submit");
    await page.waitForFunction(() => ["done", "failed"].includes(document.querySelector("#video-stage")?.dataset.state),
                               { timeout: 300_000 });
    seen.video_stage = await text(page, "#video-stage");
    await sleep(2000);
    seen.video_ready = await page.evaluate(() => ["#video-source", "#video-result"].map((s) => document.querySelector(s).readyState));
    seen.video_result_error = await page.evaluate(() => document.querySelector("#video-result").error?.code ?? null);
  }
} catch (e) {
  seen.failed = String(e?.stack ?? e);
} finally {
  save();
  await browser.close();
}
