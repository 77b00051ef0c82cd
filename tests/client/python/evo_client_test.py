"""The Python client (client/python/evo_client) against a real evod on a loopback port.

    EVOD=build/bin/evod PYTHONPATH=build/client/python EVO_EXAMPLES_DIR=client/python/examples \
      EVO_ROBOTS_DIR=server/robots /usr/bin/python3 tests/client/python/evo_client_test.py

Exit code 0: every check passed; 1: one failed; 77: python3-grpcio is not installed (a skip).
"""

import concurrent.futures
import hashlib
import importlib.util
import json
import os
import pathlib
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
import unittest

try:
    import grpc
except ImportError:
    print("SKIPPED: python3-grpcio is not installed (deploy/install-deps.sh installs it)")
    sys.exit(77)

import evo_client
from evo_client.v1 import evo_pb2, evo_pb2_grpc

EVOD = os.environ["EVOD"]


def free_port():
    """A loopback port that was free a moment ago (for an evod that must come back on the same one)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Evod:
    """A real evod with its own state directory, its log in STATE_DIR.log."""

    def __init__(self, state_dir, listen="127.0.0.1:0"):
        self.state_dir = state_dir
        self.listen = listen
        self.process = None
        self.address = None

    def start(self):
        """Starts evod and waits for its "evod: listening on ADDRESS" line."""
        with open(self.state_dir + ".log", "ab") as log:
            self.process = subprocess.Popen(
                [EVOD, "--listen", self.listen, "--state-dir", self.state_dir, "--worker-threads", "1"],
                stdout=subprocess.PIPE, stderr=log)
        ready, _, _ = select.select([self.process.stdout], [], [], 30)
        line = self.process.stdout.readline().decode() if ready else ""
        self.process.stdout.close()
        prefix = "evod: listening on "
        if not line.startswith(prefix):
            self.process.kill()
            raise RuntimeError(f'evod did not start; it printed "{line}"; log: {self.state_dir}.log')
        self.address = line[len(prefix):].strip()
        return self

    def stop(self, sig=signal.SIGTERM):
        """Sends `sig` and returns the exit status."""
        self.process.send_signal(sig)
        return self.process.wait(30)


def sphere_job(generations, **fields):
    """A small sphere job on the CPU backend."""
    return {"task": "sphere", "dimensions": 8, "backend": "cpu", "threads": 1, "seed": 3,
            "es": {"population": 12}, "budget": {"generations": generations}, **fields}


def slow_job(generations):
    """A job whose generations take long enough to act on it while it runs (tenths of a second each)."""
    return {"task": "rastrigin", "dimensions": 20000, "backend": "cpu", "threads": 1,
            "es": {"population": 31}, "budget": {"generations": generations}}


class EvoClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.TemporaryDirectory(prefix="evo-python-client-")
        cls.evod = Evod(os.path.join(cls.dir.name, "state")).start()
        cls.evo = evo_client.connect(cls.evod.address)

    @classmethod
    def tearDownClass(cls):
        cls.evo.close()
        cls.evod.stop()
        cls.dir.cleanup()

    def path(self, name):
        return os.path.join(self.dir.name, name)

    def wait_for_state(self, job_id, *states):
        """The job's record once it is in one of `states` (about 10 s at most)."""
        for _ in range(500):
            job = self.evo.get(job_id)
            if job.state in states:
                return job
            time.sleep(0.02)
        self.fail(f"{job_id} is still {evo_client.state_name(job.state)}")

    def check_history_and_champion(self, job, reports):
        """What every finished job serves: a history row per generation equal to the watched report, and a
        champion whose bytes hash to the header's SHA-256 and carry the job's best fitness."""
        self.assertEqual(job.state, evo_pb2.JOB_STATE_SUCCEEDED, job.message)
        generations = list(range(job.generations_budget + 1))
        self.assertEqual([r.generation for r in reports], generations)
        rows = self.evo.history(job.id)
        self.assertEqual([row["generation"] for row in rows], generations)
        # the same values bit for bit (NaN included, which == would refuse)
        for row, report in zip(rows, reports):
            self.assertEqual(evo_pb2.GenerationReport(**row).SerializeToString(), report.SerializeToString())
        self.assertEqual(rows[-1]["best_ever"], job.best_fitness)

        path = self.path(f"{job.id}.champion.json")
        header = self.evo.download_champion(job.id, path)
        data = pathlib.Path(path).read_bytes()
        self.assertEqual(len(data), header.total_bytes)
        self.assertEqual(hashlib.sha256(data).hexdigest(), header.sha256)
        self.assertEqual(header.fitness, job.best_fitness)
        champion = json.loads(data)
        self.assertEqual(champion["format"], "evo.champion")
        self.assertEqual(champion["provenance"]["job_id"], job.id)
        return champion

    def test_a_sphere_job_runs_to_its_budget_with_history_and_champion(self):
        job = self.evo.submit(sphere_job(15))
        self.assertEqual(job.spec.budget.generations, 15)
        reports = list(self.evo.watch(job.id))
        champion = self.check_history_and_champion(self.evo.get(job.id), reports)
        self.assertEqual(len(champion["genes"]), 8)
        # a watch from a later generation starts there
        self.assertEqual([r.generation for r in self.evo.watch(job.id, from_generation=12)], [12, 13, 14, 15])
        self.assertIn(job.id, [j.id for j in self.evo.list(states=["succeeded"])])
        self.assertNotIn(job.id, [j.id for j in self.evo.list(states=["running", "queued"])])

    def test_a_quadruped_walk_job_reports_its_episodes(self):
        job = self.evo.submit({"task": "walk", "backend": "cpu", "threads": 1,
                               "walk": {"robot": "quadruped", "hidden": 2, "seconds": 0.3},
                               "es": {"population": 4}, "budget": {"generations": 2}})
        reports = list(self.evo.watch(job.id))
        self.check_history_and_champion(self.evo.get(job.id), reports)
        self.assertTrue(all(r.episodes >= 4 for r in reports), reports)

    def test_presets_job_files_and_overrides_make_the_spec(self):
        self.assertIn("sphere", evo_client.presets())
        self.assertIn("quadruped-walk", evo_client.presets())
        job = self.evo.submit(preset="sphere", overrides={"backend": "cpu", "budget": {"generations": 2}})
        self.assertEqual(job.spec.name, "sphere")
        self.assertEqual(job.spec.backend, "cpu")
        self.assertEqual(job.generations_budget, 2)

        # a job file whose robot is a path next to it: its text goes into walk.robot_file
        robot = pathlib.Path(os.environ["EVO_ROBOTS_DIR"], "quadruped.robot").read_text()
        pathlib.Path(self.path("my.robot")).write_text(robot)
        job_file = self.path("walker.json")
        pathlib.Path(job_file).write_text(json.dumps(
            {"task": "walk", "backend": "cpu", "walk": {"robot": "my.robot", "hidden": 2, "seconds": 0.2},
             "es": {"population": 4}, "budget": {"generations": 1}}))
        job = self.evo.submit(job_file)
        self.assertEqual(self.evo.get(job.id).spec.walk.robot_file, robot)
        self.assertEqual(self.evo.cancel(job.id).id, job.id)

    def test_a_bad_job_is_refused_with_the_field_named(self):
        with self.assertRaises(evo_client.EvoError) as refused:
            self.evo.submit(sphere_job(3, es={"population": 1}))
        self.assertEqual(refused.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("es.population = 1", refused.exception.details)
        # what the proto does not have never leaves the client
        with self.assertRaises(ValueError) as unknown:
            self.evo.submit({"es": {"populaton": 10}})
        self.assertIn("populaton", str(unknown.exception))
        with self.assertRaises(ValueError) as preset:
            self.evo.submit(preset="spehre")
        self.assertIn("spehre", str(preset.exception))
        self.assertIn("quadruped-walk", str(preset.exception))
        with self.assertRaises(ValueError):
            self.evo.submit(sphere_job(3), preset="sphere")
        with self.assertRaises(ValueError) as not_a_file:
            self.evo.submit("sphere")
        self.assertIn('submit(preset="sphere")', str(not_a_file.exception))
        job_file = self.path("lost-robot.json")
        pathlib.Path(job_file).write_text(json.dumps({"task": "walk", "walk": {"robot": "lost.robot"}}))
        with self.assertRaises(ValueError) as lost:
            self.evo.submit(job_file)
        self.assertIn("walk.robot", str(lost.exception))
        self.assertIn(self.path("lost.robot"), str(lost.exception))
        with self.assertRaises(ValueError) as state:
            self.evo.list(states=["runing"])
        self.assertIn("runing", str(state.exception))
        self.assertIn("cancelled", str(state.exception))

    def test_an_unknown_job_is_not_found_in_every_call(self):
        for call in (self.evo.get, self.evo.cancel, self.evo.pause, self.evo.resume, self.evo.history,
                     self.evo.delete, self.evo.archive, self.evo.unarchive,
                     lambda job_id: self.evo.extend(job_id, generations=5),
                     lambda job_id: self.evo.update_labels(job_id, set={"team": "legs"}),
                     lambda job_id: list(self.evo.watch(job_id)),
                     lambda job_id: self.evo.download_champion(job_id, self.path("never.json"))):
            with self.assertRaises(evo_client.EvoError) as missing:
                call("job-999999")
            self.assertEqual(missing.exception.code, grpc.StatusCode.NOT_FOUND)
            self.assertIn('"job-999999"', missing.exception.details)
        self.assertFalse(os.path.exists(self.path("never.json")))

    def test_pause_resume_and_cancel_change_the_state(self):
        job = self.evo.submit(slow_job(5000))
        self.evo.pause(job.id)
        self.wait_for_state(job.id, evo_pb2.JOB_STATE_PAUSED)
        with self.assertRaises(evo_client.EvoError) as again:
            self.evo.pause(job.id)
        self.assertEqual(again.exception.code, grpc.StatusCode.FAILED_PRECONDITION)
        self.assertIn(self.evo.resume(job.id).state, (evo_pb2.JOB_STATE_QUEUED, evo_pb2.JOB_STATE_RUNNING))
        self.evo.cancel(job.id)
        list(self.evo.watch(job.id))  # ends once the job has
        self.assertEqual(self.evo.get(job.id).state, evo_pb2.JOB_STATE_CANCELLED)
        with self.assertRaises(evo_client.EvoError) as ended:
            self.evo.cancel(job.id)
        self.assertEqual(ended.exception.code, grpc.StatusCode.FAILED_PRECONDITION)

    def test_extend_continues_a_finished_job_as_if_its_budget_had_been_larger(self):
        job = self.evo.submit(sphere_job(6))
        list(self.evo.watch(job.id))
        before = self.evo.history(job.id)
        extended = self.evo.extend(job.id, generations=12, target_fitness=1.0, max_seconds=600)
        self.assertIn(extended.state, (evo_pb2.JOB_STATE_QUEUED, evo_pb2.JOB_STATE_RUNNING))
        budget = extended.spec.budget
        self.assertEqual((budget.generations, budget.target_fitness, budget.max_seconds), (12, 1.0, 600))
        self.assertEqual([r.generation for r in self.evo.watch(job.id, from_generation=7)], list(range(7, 13)))
        job = self.evo.get(job.id)
        self.assertEqual(job.state, evo_pb2.JOB_STATE_SUCCEEDED, job.message)
        self.assertEqual((job.generation, job.generations_budget), (12, 12))
        rows = self.evo.history(job.id)
        self.assertEqual([row["generation"] for row in rows], list(range(13)))
        # the generations run before are kept bit for bit
        serialized = lambda rows: [evo_pb2.GenerationReport(**row).SerializeToString() for row in rows]
        self.assertEqual(serialized(rows[:7]), serialized(before))
        # and the new ones are those of a job that had the larger budget from the start
        fresh = self.evo.submit(sphere_job(12))
        list(self.evo.watch(fresh.id))
        fitness = lambda rows: [(row["max"], row["mean"], row["best_ever"]) for row in rows]
        self.assertEqual(fitness(rows), fitness(self.evo.history(fresh.id)))

        with self.assertRaises(evo_client.EvoError) as reached:
            self.evo.extend(job.id, generations=5)
        self.assertEqual(reached.exception.code, grpc.StatusCode.FAILED_PRECONDITION)
        self.assertIn("already reached", reached.exception.details)
        with self.assertRaises(evo_client.EvoError) as nothing:
            self.evo.extend(job.id)
        self.assertEqual(nothing.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("budget.generations", nothing.exception.details)

    def test_delete_removes_a_finished_job_for_good(self):
        job = self.evo.submit(slow_job(5000))
        for call in (self.evo.delete, self.evo.archive):
            with self.assertRaises(evo_client.EvoError) as live:
                call(job.id)
            self.assertEqual(live.exception.code, grpc.StatusCode.FAILED_PRECONDITION)
            self.assertIn("only a finished job", live.exception.details)
        self.evo.cancel(job.id)
        list(self.evo.watch(job.id))
        self.assertEqual(self.evo.delete(job.id).state, evo_pb2.JOB_STATE_CANCELLED)
        for call in (self.evo.get, self.evo.history, self.evo.delete):
            with self.assertRaises(evo_client.EvoError) as gone:
                call(job.id)
            self.assertEqual(gone.exception.code, grpc.StatusCode.NOT_FOUND)
        self.assertNotIn(job.id, [j.id for j in self.evo.list(archived="included")])

    def test_archive_hides_a_finished_job_from_list_until_unarchived(self):
        job = self.evo.submit(sphere_job(2))
        list(self.evo.watch(job.id))
        ids = lambda **archived: [j.id for j in self.evo.list(**archived)]
        self.assertTrue(self.evo.archive(job.id).archived)
        self.assertNotIn(job.id, ids())
        self.assertIn(job.id, ids(archived="only"))
        self.assertTrue(all(j.archived for j in self.evo.list(archived="only")))
        self.assertEqual(sorted(ids(archived="included")), sorted(ids() + ids(archived="only")))
        # it keeps what it holds, and archiving it again changes nothing
        self.assertEqual(len(self.evo.history(job.id)), 3)
        self.assertTrue(self.evo.archive(job.id).archived)
        self.assertFalse(self.evo.unarchive(job.id).archived)
        self.assertIn(job.id, ids())
        self.assertNotIn(job.id, ids(archived="only"))
        for wrong in ("all", True):
            with self.assertRaises(ValueError) as unknown:
                self.evo.list(archived=wrong)
            self.assertIn(repr(wrong), str(unknown.exception))
            self.assertIn("excluded, only, included", str(unknown.exception))

    def test_labels_are_set_and_removed(self):
        job = self.evo.submit(sphere_job(1, labels={"team": "legs"}))
        labels = lambda job: dict(job.spec.labels)
        self.assertEqual(labels(self.evo.update_labels(job.id, set={"trial": "3"})), {"team": "legs", "trial": "3"})
        changed = self.evo.update_labels(job.id, set={"trial": "4"}, remove=["team", "never-there"])
        self.assertEqual(labels(changed), {"trial": "4"})
        self.assertEqual(labels(self.evo.get(job.id)), {"trial": "4"})
        self.assertEqual([j.id for j in self.evo.list(labels={"trial": "4"})], [job.id])
        # a label the rules refuse changes nothing
        for refused, named in (({"set": {"Bad Key": "x"}, "remove": ["trial"]}, '"Bad Key"'),
                               ({"set": {"trial": "5"}, "remove": ["trial"]}, "both set and removed")):
            with self.assertRaises(evo_client.EvoError) as invalid:
                self.evo.update_labels(job.id, **refused)
            self.assertEqual(invalid.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
            self.assertIn(named, invalid.exception.details)
        self.assertEqual(labels(self.evo.get(job.id)), {"trial": "4"})
        # what would change nothing, or remove the wrong keys, never leaves the client
        with self.assertRaises(ValueError):
            self.evo.update_labels(job.id)
        with self.assertRaises(ValueError) as one_string:
            self.evo.update_labels(job.id, remove="trial")
        self.assertIn("remove=['trial']", str(one_string.exception))

    def test_server_info_is_the_servers(self):
        info = self.evo.server_info()
        version = subprocess.run([EVOD, "--version"], capture_output=True, text=True, check=True).stdout
        self.assertIn(info.version, version)
        self.assertIn("cpu", info.backends)
        self.assertEqual(info.worker_threads, 1)
        self.assertEqual(info.jobs_total, len(self.evo.list(archived="included")))

    @unittest.skipUnless(importlib.util.find_spec("pandas"), "pandas is not installed")
    def test_history_frame_is_the_history(self):
        job = self.evo.submit(sphere_job(3))
        list(self.evo.watch(job.id))
        frame = self.evo.history_frame(job.id)
        self.assertEqual(list(frame.index), [0, 1, 2, 3])
        self.assertEqual(list(frame["best_ever"]), [row["best_ever"] for row in self.evo.history(job.id)])

    def test_the_example_follows_a_job_to_its_end(self):
        example = pathlib.Path(os.environ["EVO_EXAMPLES_DIR"], "follow_job.py")
        run = subprocess.run([sys.executable, str(example), "--server", self.evod.address, "--generations", "4",
                              "--no-plot"], capture_output=True, text=True, timeout=120)
        self.assertEqual(run.returncode, 0, run.stderr)
        job_id = run.stdout.split()[1]
        self.assertIn(f"{job_id} succeeded", run.stdout)
        rows = self.evo.history(job_id)
        self.assertEqual(len(rows), 5)
        # the table ends with the last generation's best fitness as the client has it
        self.assertIn(f"{rows[-1]['best_ever']:.6g}", run.stdout.splitlines()[-1])

    @unittest.skipUnless(importlib.util.find_spec("matplotlib"), "matplotlib is not installed")
    def test_the_example_plots_with_matplotlib(self):
        example = pathlib.Path(os.environ["EVO_EXAMPLES_DIR"], "follow_job.py")
        plot = self.path("history.png")
        run = subprocess.run([sys.executable, str(example), "--server", self.evod.address, "--generations", "2",
                              "--plot", plot], capture_output=True, text=True, timeout=120)
        self.assertEqual(run.returncode, 0, run.stderr)
        self.assertEqual(pathlib.Path(plot).read_bytes()[:8], b"\x89PNG\r\n\x1a\n")


class InstallTest(unittest.TestCase):
    def test_cmake_install_puts_the_package_with_its_generated_modules_in_the_site_dir(self):
        with tempfile.TemporaryDirectory(prefix="evo-python-install-") as prefix:
            subprocess.run([os.environ["CMAKE_COMMAND"], "--install", os.environ["EVO_BUILD_DIR"], "--prefix", prefix,
                            "--component", "python"], check=True, capture_output=True)
            site = os.path.join(prefix, os.environ["EVO_PYTHON_INSTALL_DIR"])
            # imported from there alone, not from the build tree
            run = subprocess.run([sys.executable, "-c", "import evo_client, evo_client.v1.evo_pb2_grpc as g; "
                                  "print(evo_client.__file__, g.__file__, evo_client.presets())"],
                                 env={**os.environ, "PYTHONPATH": site}, capture_output=True, text=True, cwd=prefix)
            self.assertEqual(run.returncode, 0, run.stderr)
            package, stub, presets = run.stdout.split(" ", 2)
            self.assertEqual(package, os.path.join(site, "evo_client", "__init__.py"))
            self.assertEqual(stub, os.path.join(site, "evo_client", "v1", "evo_pb2_grpc.py"))
            self.assertIn("quadruped-walk", presets)
            self.assertFalse(os.path.exists(os.path.join(site, "evo")), "no top-level package evo")


class WatchReconnectionTest(unittest.TestCase):
    def test_a_watch_goes_on_across_a_restart_of_evod_without_gaps_or_repeats(self):
        directory = tempfile.TemporaryDirectory(prefix="evo-python-client-")
        self.addCleanup(directory.cleanup)  # after the evods have stopped: cleanups run last first
        state = os.path.join(directory.name, "state")
        address = f"127.0.0.1:{free_port()}"
        evod = self.start_evod(state, address)
        with evo_client.connect(address) as evo:
            job = evo.submit(slow_job(40))
            generations = []
            for report in evo.watch(job.id):
                generations.append(report.generation)
                if len(generations) == 3:
                    self.assertEqual(evod.stop(), 0)  # SIGTERM: the job checkpoints first
                    evod = self.start_evod(state, address)
            self.assertEqual(generations, list(range(41)))
            self.assertEqual(evo.get(job.id).state, evo_pb2.JOB_STATE_SUCCEEDED)

    def start_evod(self, state, address):
        """An evod that the test stops when it ends, whether it passed or not."""
        evod = Evod(state, address).start()
        self.addCleanup(evod.stop)
        return evod


class FakeEvod(evo_pb2_grpc.EvoServicer):
    """Serves a champion whose bytes do not match its header."""

    def DownloadChampion(self, request, context):
        yield evo_pb2.ChampionChunk(header=evo_pb2.ChampionHeader(
            total_bytes=5, sha256=hashlib.sha256(b"right").hexdigest()))
        yield evo_pb2.ChampionChunk(data=b"wrong")


class ChampionCheckTest(unittest.TestCase):
    def test_a_champion_that_does_not_match_its_header_is_not_written(self):
        server = grpc.server(concurrent.futures.ThreadPoolExecutor(max_workers=2))
        evo_pb2_grpc.add_EvoServicer_to_server(FakeEvod(), server)
        port = server.add_insecure_port("127.0.0.1:0")
        server.start()
        try:
            with tempfile.TemporaryDirectory() as d, evo_client.connect(f"127.0.0.1:{port}") as evo:
                path = os.path.join(d, "champion.json")
                pathlib.Path(path).write_text("the old file")
                with self.assertRaises(evo_client.EvoError) as mismatch:
                    evo.download_champion("job-000001", path)
                self.assertEqual(mismatch.exception.code, grpc.StatusCode.DATA_LOSS)
                self.assertIn(hashlib.sha256(b"wrong").hexdigest(), mismatch.exception.details)
                self.assertEqual(pathlib.Path(path).read_text(), "the old file")
                self.assertEqual(os.listdir(d), ["champion.json"])
        finally:
            server.stop(None)


if __name__ == "__main__":
    unittest.main(verbosity=2)
