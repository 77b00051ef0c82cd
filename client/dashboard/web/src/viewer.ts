// The 3D view of a replayed episode (evo::replay_scene_json): the robot's bodies as their spheres, boxes and
// capsules, the ground grid, footfalls as they happen, the goal marker, with play / pause / scrub / speed and
// a camera that follows the robot. World frame as the simulation's: metres, z up.
import * as THREE from 'three';

export interface SceneBody {
  name: string;
  shape: 'sphere' | 'box' | 'capsule';
  radius?: number;
  length?: number;
  axis?: number;
  size?: [number, number, number];
  foot: boolean;
}

export interface Scene {
  format: string;
  task: string;
  job_id: string;
  generation: number;
  fitness: number | null;
  replayed_fitness: number | null;
  identical: boolean;
  robot?: { name: string; bodies: SceneBody[]; torso: number; feet: number[] };
  motion?: { times: number[]; poses: number[]; footfalls: { foot: number; time: number; x: number; y: number }[] };
  goal?: [number, number];
  gait?: Record<string, unknown>;
  gait_text?: string;
}

const footColours = [0x2e7dd7, 0xd7702e, 0x3aa655, 0xa63aa6];
const poseValues = 7;

function bodyGeometry(b: SceneBody): THREE.BufferGeometry {
  switch (b.shape) {
    case 'box':
      return new THREE.BoxGeometry(...(b.size ?? [0.1, 0.1, 0.1]));
    case 'capsule': {
      // three's capsule lies along its y axis; the body's along its `axis`
      const g = new THREE.CapsuleGeometry(b.radius ?? 0.05, b.length ?? 0.1, 6, 16);
      if (b.axis === 0) g.rotateZ(-Math.PI / 2);
      if (b.axis === 2) g.rotateX(Math.PI / 2);
      return g;
    }
    default:
      return new THREE.SphereGeometry(b.radius ?? 0.05, 24, 16);
  }
}

// The ground: a 200 m square at z = 0 with a line every metre (a texture, so that near lines are as sharp as far
// ones on every renderer).
function groundGrid(): THREE.Mesh {
  const cell = document.createElement('canvas');
  cell.width = cell.height = 128;
  const g = cell.getContext('2d')!;
  g.fillStyle = '#e4e9ee';
  g.fillRect(0, 0, 128, 128);
  g.strokeStyle = '#a9b4bf';
  g.lineWidth = 3;
  g.strokeRect(0, 0, 128, 128);
  const texture = new THREE.CanvasTexture(cell);
  texture.wrapS = texture.wrapT = THREE.RepeatWrapping;
  texture.repeat.set(200, 200);
  texture.anisotropy = 8;
  texture.colorSpace = THREE.SRGBColorSpace;
  return new THREE.Mesh(new THREE.PlaneGeometry(200, 200), new THREE.MeshBasicMaterial({ map: texture }));
}

export class Viewer {
  readonly element: HTMLElement;
  readonly canvas: HTMLCanvasElement;
  private readonly renderer: THREE.WebGLRenderer;
  private readonly scene = new THREE.Scene();
  private readonly camera = new THREE.PerspectiveCamera(45, 16 / 9, 0.1, 200);
  private readonly bodies: THREE.Mesh[] = [];
  private readonly footprints: { mark: THREE.Mesh; time: number }[] = [];
  private readonly times: number[];
  private readonly poses: number[];
  private readonly torso: number;
  private readonly goal?: THREE.Vector3;  // the goal task's destination, on the ground
  private frame = 0;
  private clock = 0;  // simulated seconds played so far (the frame shown is the last one at or before it)
  private playing = true;
  private speed = 1;
  private follow = true;
  private last = 0;
  private running = true;
  private readonly scrub: HTMLInputElement;
  private readonly playButton: HTMLButtonElement;
  private readonly timeLabel: HTMLSpanElement;

  constructor(scene: Scene) {
    if (!scene.robot || !scene.motion) throw new Error('this replay has no robot to show (task ' + scene.task + ')');
    this.times = scene.motion.times;
    this.poses = scene.motion.poses;
    this.torso = scene.robot.torso;

    this.element = document.createElement('div');
    this.element.className = 'viewer';
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.canvas = this.renderer.domElement;
    this.canvas.className = 'viewer-canvas';
    this.element.append(this.canvas);

    this.scene.background = new THREE.Color(0xeef2f6);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.8);
    sun.position.set(3, -4, 8);
    this.scene.add(sun);
    this.scene.add(groundGrid());
    this.camera.up.set(0, 0, 1);

    for (const b of scene.robot.bodies) {
      const colour = b.foot ? 0x44505c : 0xb8c4d0;
      const mesh = new THREE.Mesh(bodyGeometry(b), new THREE.MeshStandardMaterial({ color: colour, roughness: 0.6 }));
      this.bodies.push(mesh);
      this.scene.add(mesh);
    }
    for (const f of scene.motion.footfalls) {
      const mark = new THREE.Mesh(
        new THREE.CircleGeometry(0.04, 20),
        new THREE.MeshBasicMaterial({ color: footColours[f.foot % footColours.length] }),
      );
      mark.position.set(f.x, f.y, 0.004);
      mark.visible = false;
      this.footprints.push({ mark, time: f.time });
      this.scene.add(mark);
    }
    if (scene.goal) {
      const goal = new THREE.Group();
      const pole = new THREE.Mesh(new THREE.CylinderGeometry(0.02, 0.02, 1.5), new THREE.MeshLambertMaterial({ color: 0xcc2222 }));
      pole.rotateX(Math.PI / 2);
      pole.position.z = 0.75;
      const ring = new THREE.Mesh(new THREE.RingGeometry(0.4, 0.5, 40), new THREE.MeshBasicMaterial({ color: 0xcc2222 }));
      ring.position.z = 0.002;
      goal.add(pole, ring);
      goal.position.set(scene.goal[0], scene.goal[1], 0);
      this.goal = goal.position.clone();
      this.scene.add(goal);
    }

    // controls
    const bar = document.createElement('div');
    bar.className = 'viewer-controls';
    this.playButton = document.createElement('button');
    this.playButton.className = 'viewer-play';
    this.playButton.onclick = () => this.setPlaying(!this.playing);
    this.scrub = document.createElement('input');
    this.scrub.type = 'range';
    this.scrub.className = 'viewer-scrub';
    this.scrub.min = '0';
    this.scrub.max = String(this.times.length - 1);
    this.scrub.oninput = () => {
      this.setPlaying(false);
      this.seek(Number(this.scrub.value));
    };
    const speed = document.createElement('select');
    speed.className = 'viewer-speed';
    for (const s of [0.25, 0.5, 1, 2, 4]) speed.add(new Option(`${s}x`, String(s), s === 1, s === 1));
    speed.onchange = () => (this.speed = Number(speed.value));
    const follow = document.createElement('label');
    const followBox = document.createElement('input');
    followBox.type = 'checkbox';
    followBox.checked = true;
    followBox.onchange = () => (this.follow = followBox.checked);
    follow.append(followBox, ' follow');
    this.timeLabel = document.createElement('span');
    this.timeLabel.className = 'viewer-time';
    bar.append(this.playButton, this.scrub, speed, follow, this.timeLabel);
    this.element.append(bar);

    this.placeCamera(true);
    this.seek(0);
    this.setPlaying(true);
    requestAnimationFrame((t) => this.tick(t));
  }

  // Stops drawing and frees the GPU's resources.
  dispose() {
    this.running = false;
    this.renderer.dispose();
  }

  setPlaying(playing: boolean) {
    this.playing = playing;
    this.playButton.textContent = playing ? 'pause' : 'play';
    if (playing && this.frame >= this.times.length - 1) this.seek(0);
  }

  // Shows frame `frame` and goes on from there.
  seek(frame: number) {
    this.show(frame);
    this.clock = this.times[this.frame];
  }

  // The frame shown now (for tests and the scrub bar).
  get shownFrame() {
    return this.frame;
  }

  private show(frame: number) {
    this.frame = Math.max(0, Math.min(frame, this.times.length - 1));
    const shown = this.times[this.frame];
    const base = this.frame * this.bodies.length * poseValues;
    this.bodies.forEach((mesh, b) => {
      const p = base + b * poseValues;
      mesh.position.set(this.poses[p], this.poses[p + 1], this.poses[p + 2]);
      // the scene's quaternions are (w, x, y, z); three's are (x, y, z, w)
      mesh.quaternion.set(this.poses[p + 4], this.poses[p + 5], this.poses[p + 6], this.poses[p + 3]);
    });
    for (const f of this.footprints) f.mark.visible = f.time <= shown;
    this.scrub.value = String(this.frame);
    const end = this.times[this.times.length - 1];
    this.timeLabel.textContent = `${shown.toFixed(2)} s / ${end.toFixed(2)} s`;
  }

  private placeCamera(jump: boolean) {
    const torso = this.bodies[this.torso].position;
    // the robot, and the goal task's destination with it: the camera looks at their midpoint from far enough
    // away for both to be in view
    let target = new THREE.Vector3(torso.x, torso.y, Math.max(0.3, torso.z * 0.8));
    let scale = Math.max(1, torso.z);
    if (this.goal) {
      const between = this.goal.distanceTo(new THREE.Vector3(torso.x, torso.y, 0));
      target = new THREE.Vector3((torso.x + this.goal.x) / 2, (torso.y + this.goal.y) / 2, target.z);
      scale = Math.max(scale, 0.45 * between);
    }
    const wanted = target.clone().add(new THREE.Vector3(-1.2, -3.2, 1.0).multiplyScalar(scale));
    if (jump) this.camera.position.copy(wanted);
    else this.camera.position.lerp(wanted, 0.08);
    this.camera.lookAt(target);
  }

  private tick(now: number) {
    if (!this.running) return;
    const elapsed = this.last === 0 ? 0 : (now - this.last) / 1000;
    this.last = now;
    if (this.playing) {
      this.clock += Math.min(elapsed, 0.1) * this.speed;
      let f = this.frame;
      while (f < this.times.length - 1 && this.times[f + 1] <= this.clock) ++f;
      this.show(f);
      if (f >= this.times.length - 1) this.setPlaying(false);
    }
    if (this.follow) this.placeCamera(false);
    const width = this.canvas.clientWidth;
    const height = this.canvas.clientHeight;
    if (width > 0 && height > 0 && (this.canvas.width !== width || this.canvas.height !== height)) {
      this.renderer.setSize(width, height, false);
      this.camera.aspect = width / height;
      this.camera.updateProjectionMatrix();
    }
    this.renderer.render(this.scene, this.camera);
    requestAnimationFrame((t) => this.tick(t));
  }
}
