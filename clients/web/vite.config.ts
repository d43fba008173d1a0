import { defineConfig } from "vite";
import { fileURLToPath } from "node:url";

// The browser decodes the same proto/ schema the services use; allow importing it from outside root.
export default defineConfig({
  base: "/",
  resolve: { alias: { "@proto": fileURLToPath(new URL("../../proto", import.meta.url)) } },
  server: { fs: { allow: [".", "../../proto"] } },
  build: { outDir: "dist", emptyOutDir: true, chunkSizeWarningLimit: 1200 },
});
