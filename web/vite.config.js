import { defineConfig } from 'vite';

// `npm run dev` serves the editor with hot reload and forwards /api to a running
// `vlgloc serve` (default 127.0.0.1:8080; override with VLGLOC_API=http://host:port).
export default defineConfig({
  base: './',
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    chunkSizeWarningLimit: 1200,
  },
  server: {
    proxy: {
      '/api': process.env.VLGLOC_API || 'http://127.0.0.1:8080',
    },
  },
});
