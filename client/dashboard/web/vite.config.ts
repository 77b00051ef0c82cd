// Builds the page as one HTML file, its script and stylesheet inline: evoctl dashboard serves it as it is,
// and evoctl replay --html writes it with a replay's scene inside, to open with no server and no network.
import { defineConfig, type Plugin } from 'vite';

// "</script" inside an inline script would end it early; "<\/script" means the same to JavaScript
const inlineScript = (code: string) => code.replace(/<\/script/gi, '<\\/script');

function inlineIntoPage(): Plugin {
  return {
    name: 'evo-inline-into-page',
    enforce: 'post',
    generateBundle(_options, bundle) {
      const page = bundle['index.html'];
      if (!page || page.type !== 'asset') throw new Error('evo-inline-into-page: no index.html in the bundle');
      let html = String(page.source);
      for (const [name, file] of Object.entries(bundle)) {
        if (file.type === 'chunk') {
          const tag = new RegExp(`<script[^>]*src="[^"]*${file.fileName}"[^>]*></script>`);
          if (!tag.test(html)) throw new Error(`evo-inline-into-page: index.html does not load ${file.fileName}`);
          html = html.replace(tag, () => `<script type="module">${inlineScript(file.code)}</script>`);
          delete bundle[name];
        } else if (file.fileName.endsWith('.css')) {
          const tag = new RegExp(`<link[^>]*href="[^"]*${file.fileName}"[^>]*>`);
          if (!tag.test(html)) throw new Error(`evo-inline-into-page: index.html does not load ${file.fileName}`);
          html = html.replace(tag, () => `<style>${String(file.source)}</style>`);
          delete bundle[name];
        }
      }
      page.source = html;
    },
  };
}

export default defineConfig({
  base: './',
  build: {
    assetsInlineLimit: Number.MAX_SAFE_INTEGER,
    cssCodeSplit: false,
    modulePreload: false,
    chunkSizeWarningLimit: 4096,
    rollupOptions: { output: { inlineDynamicImports: true } },
  },
  plugins: [inlineIntoPage()],
});
