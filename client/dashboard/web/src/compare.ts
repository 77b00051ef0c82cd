// Several jobs' fitness curves overlaid, from their histories.
import { history } from './api';
import { el } from './format';
import { overlay } from './plots';

export function comparePage(root: HTMLElement, ids: string[]): () => void {
  const back = Object.assign(el('a', '', '← jobs'), { href: '#/' });
  const status = el('p', 'status', `loading ${ids.join(', ')}…`);
  root.replaceChildren(el('p', '', back), el('h1', '', 'Compare'), status);
  Promise.all(ids.map(async (id) => ({ id, reports: await history(id) })))
    .then((runs) => {
      status.textContent = runs.map((r) => `${r.id}: ${r.reports.length} generations`).join('; ');
      root.append(overlay(runs));
    })
    .catch((e) => (status.textContent = String(e)));
  return () => {};
}
