// Small page helpers shared by the panels: element lookup, the status line, downloads.
import { ApiError } from "./api";

export const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;

export function say(message: string, error = false) {
  const status = $<HTMLParagraphElement>("status");
  status.textContent = message;
  status.classList.toggle("error", error);
}

export function explain(e: unknown): string {
  return e instanceof ApiError || e instanceof Error ? e.message : String(e);
}

export function saveBlob(blob: Blob, name: string) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

export function el<K extends keyof HTMLElementTagNameMap>(tag: K, props: Partial<HTMLElementTagNameMap[K]> = {},
                                                          ...children: (Node | string)[]): HTMLElementTagNameMap[K] {
  const node = Object.assign(document.createElement(tag), props);
  node.append(...children);
  return node;
}
