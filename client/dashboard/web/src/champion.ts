// A champion's replay as the page shows it: the 3D view, and the gait report with its verdict.
import { get } from './api';
import { el, fitness } from './format';
import { Viewer, type Scene } from './viewer';

let current: Viewer | undefined;

export function sceneView(scene: Scene): HTMLElement {
  current?.dispose();
  const box = el('div', 'replay');
  const head = el(
    'p',
    'replay-head',
    `${scene.robot?.name ?? scene.task}, champion of generation ${scene.generation}` +
      `${scene.job_id ? ` of ${scene.job_id}` : ''}: fitness ${fitness(scene.replayed_fitness ?? NaN)} replayed, ` +
      `${fitness(scene.fitness ?? NaN)} recorded, ${scene.identical ? 'identical' : 'DIFFERENT'}`,
  );
  box.append(head);
  if (scene.robot && scene.motion) {
    current = new Viewer(scene);
    box.append(current.element);
    (window as unknown as { evoViewer?: Viewer }).evoViewer = current;
  }
  if (scene.gait_text) box.append(el('pre', 'gait', scene.gait_text));
  return box;
}

export async function championView(path: string): Promise<HTMLElement> {
  return sceneView(await get<Scene>(path));
}
