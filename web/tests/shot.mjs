// Manual look: node tests/shot.mjs → test-results/look-*.png at tablet and desktop sizes.
import { startEnv } from './harness.js';
const env = await startEnv({ contextOptions: { hasTouch: true } });
try {
  const map = env.freshMap('look');
  for (const [w, h] of [[820, 1180], [1180, 820], [844, 390], [1600, 1000]]) {
    const page = await env.openEditor(map, { viewport: { width: w, height: h } });
    await page.waitForTimeout(500);
    await env.screenshot(page, `look-${w}x${h}`);
    await page.close();
  }
} finally {
  console.log(env.log.filter((l) => l.includes('[page')).join(''));
  await env.stop();
}
