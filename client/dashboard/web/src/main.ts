// The page: the dashboard (jobs, a job, a comparison; routed by the URL's #fragment) when served by evoctl
// dashboard, or one champion's replay when evoctl replay --html has put its scene in the page.
import './style.css';
import { comparePage } from './compare';
import { sceneView } from './champion';
import { jobPage } from './job';
import { jobsPage } from './jobs';
import { el } from './format';
import type { Scene } from './viewer';

const app = document.getElementById('app')!;
const inlined = document.getElementById('evo-replay')?.textContent?.trim();

if (inlined) {
  const scene = JSON.parse(inlined) as Scene;
  document.title = `evo replay: ${scene.robot?.name ?? scene.task}, generation ${scene.generation}`;
  app.replaceChildren(el('h1', '', 'evo replay'), sceneView(scene));
} else {
  let leave: () => void = () => {};
  const route = () => {
    leave();
    const [, page, arg] = location.hash.split('/');
    if (page === 'job' && arg) leave = jobPage(app, decodeURIComponent(arg));
    else if (page === 'compare' && arg) leave = comparePage(app, arg.split(',').map(decodeURIComponent));
    else leave = jobsPage(app);
  };
  window.addEventListener('hashchange', route);
  route();
}
