// The dashboard's API (client/dashboard/server.hpp): evod's messages in protobuf's JSON mapping with the
// proto's field names, where 64-bit integers are strings and non-finite floats are "NaN" or "Infinity".

export type Json = Record<string, unknown>;

export interface Job {
  id: string;
  spec: Json & { name?: string; task?: string; labels?: Record<string, string>; walk?: Json; es?: Json };
  state: string;
  message: string;
  generation: number;
  generations_budget: number;
  evaluations: number;
  best_fitness: number;
  best_generation: number;
  backend: string;
  device: string;
  running_seconds: number;
  controllers: string;
}

export interface Report {
  generation: number;
  evaluations: number;
  max: number;
  min: number;
  mean: number;
  std: number;
  best_ever: number;
  elapsed_seconds: number;
  es_seconds: number;
  evaluation_seconds: number;
  physics_seconds: number;
  controller_seconds: number;
  episodes: number;
  falls: number;
  physics_steps: number;
  center_fitness: number;
}

// A number from the JSON mapping: numbers, strings of numbers, "NaN", "Infinity"; missing: NaN.
export function num(v: unknown): number {
  if (typeof v === 'number') return v;
  if (typeof v === 'string') return Number(v);
  return NaN;
}

const jobNumbers = ['generation', 'generations_budget', 'evaluations', 'best_fitness', 'best_generation', 'running_seconds'];
const reportNumbers = [
  'generation', 'evaluations', 'max', 'min', 'mean', 'std', 'best_ever', 'elapsed_seconds', 'es_seconds',
  'evaluation_seconds', 'physics_seconds', 'controller_seconds', 'episodes', 'falls', 'physics_steps', 'center_fitness',
];

function withNumbers<T>(raw: Json, fields: string[]): T {
  const out: Json = { ...raw };
  for (const f of fields) out[f] = num(raw[f]);
  return out as T;
}

export const toJob = (raw: Json) => withNumbers<Job>(raw, jobNumbers);
export const toReport = (raw: Json) => withNumbers<Report>(raw, reportNumbers);

// The short name of a state: "JOB_STATE_RUNNING" -> "running".
export const stateName = (state: string) => state.replace(/^JOB_STATE_/, '').toLowerCase();
export const isFinal = (state: string) => ['succeeded', 'failed', 'cancelled'].includes(stateName(state));

export class ApiError extends Error {
  constructor(readonly code: string, message: string) {
    super(message);
  }
}

async function answer(response: Response): Promise<unknown> {
  const text = await response.text();
  let body: unknown;
  try {
    body = JSON.parse(text);
  } catch {
    throw new ApiError(String(response.status), text || response.statusText);
  }
  if (!response.ok) {
    const e = body as { code?: string; message?: string };
    throw new ApiError(e.code ?? String(response.status), e.message ?? response.statusText);
  }
  return body;
}

export async function get<T = unknown>(path: string): Promise<T> {
  return (await answer(await fetch(path))) as T;
}

export async function post<T = unknown>(path: string, body?: unknown): Promise<T> {
  const init: RequestInit = { method: 'POST' };
  if (body !== undefined) {
    init.body = JSON.stringify(body);
    init.headers = { 'Content-Type': 'application/json' };
  }
  return (await answer(await fetch(path, init))) as T;
}

export const listJobs = async () => ((await get<{ jobs?: Json[] }>('/api/jobs')).jobs ?? []).map(toJob);
export const getJob = async (id: string) => toJob(await get<Json>(`/api/jobs/${id}`));
export const jobAction = async (id: string, action: 'pause' | 'resume' | 'cancel') =>
  toJob(await post<Json>(`/api/jobs/${id}/${action}`));
export const history = async (id: string) =>
  ((await get<{ reports?: Json[] }>(`/api/jobs/${id}/history`)).reports ?? []).map(toReport);

// Follows an event stream of the API, calling `handlers[name]` with each event's parsed data, until one of the
// events named in `until` has been handled, or the returned function is called. A broken connection is
// reconnected by the browser, which resumes after the last event it saw.
export function follow(path: string, handlers: Record<string, (data: Json) => void>, until: string[] = []): () => void {
  const source = new EventSource(path);
  const stop = () => source.close();
  for (const [name, handler] of Object.entries(handlers)) {
    source.addEventListener(name, (e) => {
      handler(JSON.parse((e as MessageEvent).data) as Json);
      if (until.includes(name)) stop();
    });
  }
  return stop;
}
