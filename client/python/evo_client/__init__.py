"""The Python client of evod, for notebooks and scripts (docs/PYTHON.md).

    import evo_client
    evo = evo_client.connect()  # $EVO_SERVER, else 127.0.0.1:7433, as evoctl
    job = evo.submit(preset="sphere", overrides={"budget": {"generations": 50}})
    for report in evo.watch(job.id):
        print(report.generation, report.best_ever)
    rows = evo.history(job.id)  # one dict per generation
    evo.download_champion(job.id, "sphere.champion.json")  # checked against its SHA-256

Every method is one call (or one stream) of the Evo service with the messages of evo.v1
(proto/evo/v1/evo.proto), generated into evo_client.v1 when evo is built; a failed call raises
EvoError with the gRPC code and the server's message.
"""

import hashlib
import os
import pathlib
import tempfile
import time

import grpc
from google.protobuf import json_format

from .v1 import evo_pb2, evo_pb2_grpc

__all__ = ["DEFAULT_SERVER", "Client", "EvoError", "connect", "evo_pb2", "load_job_file", "presets", "state_name"]

# The address evoctl talks to when neither --server nor EVO_SERVER says otherwise (client/evo_client.hpp).
DEFAULT_SERVER = "127.0.0.1:7433"

# Unary calls fail with DEADLINE_EXCEEDED after this long, s (evoctl's Client::kCallTimeout).
CALL_TIMEOUT_SECONDS = 30

# How a broken watch stream is reconnected (evoctl's RetryPolicy): this many tries in a row, waiting the
# first delay, then twice as long each time up to the longest; a report received resets the count.
WATCH_RECONNECT_ATTEMPTS = 8
WATCH_FIRST_DELAY_SECONDS = 0.25
WATCH_MAX_DELAY_SECONDS = 5.0

_PRESETS_DIR = pathlib.Path(__file__).parent / "presets"
_FINAL_STATES = (evo_pb2.JOB_STATE_SUCCEEDED, evo_pb2.JOB_STATE_FAILED, evo_pb2.JOB_STATE_CANCELLED)


class EvoError(Exception):
    """A call that failed: `code` is its grpc.StatusCode, `details` the server's message.

    A downloaded champion that does not match its header raises it too, with code DATA_LOSS.
    """

    def __init__(self, code, details):
        super().__init__(f"{code.name}: {details}")
        self.code = code
        self.details = details


def connect(address=None):
    """A client of the evod at `address` (host:port); None: $EVO_SERVER when set, else DEFAULT_SERVER.

    Nothing is sent until the first call.
    """
    return Client(address or os.environ.get("EVO_SERVER") or DEFAULT_SERVER)


def presets():
    """The names of the presets (client/presets/NAME.json, installed with the package)."""
    return sorted(p.stem for p in _PRESETS_DIR.glob("*.json"))


def load_job_file(path):
    """A job file (protobuf's JSON mapping of JobSpec) as a JobSpec, as `evoctl submit FILE` reads it.

    A walk.robot that names a path (it has a '/' or ends in .robot) is read, relative to the job file's
    directory, into walk.robot_file. An unknown field, or a robot file that cannot be read, raises ValueError
    naming it and the job file.
    """
    path = pathlib.Path(path)
    spec = _parse_job(path.read_text(), f"job file {path}")
    robot = spec.walk.robot
    if "/" in robot or robot.endswith(".robot"):
        robot_path = path.parent / robot
        try:
            spec.walk.robot_file = robot_path.read_text()
        except OSError as e:
            raise ValueError(f"job file {path}: walk.robot: cannot read robot file {robot_path}: "
                             f"{e.strerror}") from None
    return spec


def _parse_job(job, what, spec=None):
    """`job` (a dict, or JSON text) merged into `spec` (a new JobSpec when None)."""
    spec = evo_pb2.JobSpec() if spec is None else spec
    try:
        if isinstance(job, str):
            json_format.Parse(job, spec)
        else:
            json_format.ParseDict(job, spec)
    except json_format.ParseError as e:
        raise ValueError(f"{what}: not a JobSpec in protobuf's JSON mapping: {e}") from None
    return spec


def state_name(state):
    """The lower-case short name of a JobState, as evoctl prints it: "running", "succeeded", ..."""
    return evo_pb2.JobState.Name(state).removeprefix("JOB_STATE_").lower()


def _enum_value(enum, prefix, value, what):
    """A value of the protobuf enum `enum` from its short name (its name without `prefix`, any case), its name
    or its number; ValueError naming `what`, the value and the short names otherwise."""
    names = [name for name in enum.keys() if not name.endswith("_UNSPECIFIED")]
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    if isinstance(value, str):
        name = value.upper()
        if not name.startswith(prefix):
            name = prefix + name
        if name in names:
            return enum.Value(name)
    known = ", ".join(name.removeprefix(prefix).lower() for name in names)
    raise ValueError(f"{what} {value!r} is not one of: {known}")


def _row(message):
    """Every field of a message by name, including those at their default."""
    return {field.name: getattr(message, field.name) for field in message.DESCRIPTOR.fields}


class Client:
    """A connection to one evod: an insecure channel and the Evo stub (`stub`, for any call not wrapped here)."""

    def __init__(self, address):
        self.address = address
        # a page of jobs carries their specs, robot files included: no cap on what the client accepts
        self.channel = grpc.insecure_channel(address, options=[("grpc.max_receive_message_length", -1)])
        self.stub = evo_pb2_grpc.EvoStub(self.channel)

    def close(self):
        self.channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _call(self, method, request):
        try:
            return method(request, timeout=CALL_TIMEOUT_SECONDS)
        except grpc.RpcError as e:
            raise EvoError(e.code(), e.details()) from None

    # --- jobs ---

    def submit(self, job=None, *, preset=None, overrides=None):
        """Submits a job and returns its record (a Job).

        `job`: a dict in protobuf's JSON mapping of JobSpec, a JobSpec, or the path of a job file
        (load_job_file); or `preset`, a name of presets(). `overrides` (a dict of the same mapping) is merged
        onto it field by field, as evoctl's flags are onto a job file; a map or list it names replaces the
        job's. Neither job nor preset: the overrides alone, every other field at its default.
        """
        if job is not None and preset is not None:
            raise ValueError("give a job or a preset, not both (overrides change either)")
        if preset is not None:
            if preset not in presets():
                raise ValueError(f'unknown preset "{preset}"; the presets are: {", ".join(presets())}')
            spec = _parse_job((_PRESETS_DIR / f"{preset}.json").read_text(), f"preset {preset}")
        elif isinstance(job, evo_pb2.JobSpec):
            spec = evo_pb2.JobSpec()
            spec.CopyFrom(job)
        elif isinstance(job, dict):
            spec = _parse_job(job, "job")
        elif job is not None:
            if job in presets() and not os.path.exists(job):
                raise ValueError(f'no job file "{job}"; for the preset, submit(preset="{job}")')
            spec = load_job_file(job)
        else:
            spec = evo_pb2.JobSpec()
        if overrides:
            _parse_job(overrides, "overrides", spec)
        return self._call(self.stub.SubmitJob, spec)

    def get(self, job_id):
        """The job's record (a Job)."""
        return self._call(self.stub.GetJob, evo_pb2.JobRequest(id=job_id))

    def list(self, states=(), labels=None, archived="excluded"):
        """Every job (a list of Job, oldest first) in one of `states` (names such as "running"; empty: all)
        carrying every one of `labels` (a dict), by archival: "excluded" (the jobs not archived), "only" (the
        archived ones) or "included" (both)."""
        request = evo_pb2.ListJobsRequest(
            states=[_enum_value(evo_pb2.JobState, "JOB_STATE_", s, "job state") for s in states],
            labels=labels or {},
            archived=_enum_value(evo_pb2.ListJobsRequest.Archived, "ARCHIVED_", archived, "archived"))
        jobs = []
        while True:
            page = self._call(self.stub.ListJobs, request)
            jobs.extend(page.jobs)
            if not page.next_page_token:
                return jobs
            request.page_token = page.next_page_token

    def cancel(self, job_id):
        """Stops the job for good; a running one after its current generation (the record returned is then
        still RUNNING)."""
        return self._call(self.stub.CancelJob, evo_pb2.JobRequest(id=job_id))

    def pause(self, job_id):
        """Stops a queued or running job and keeps its checkpoint (a running one after its current
        generation)."""
        return self._call(self.stub.PauseJob, evo_pb2.JobRequest(id=job_id))

    def resume(self, job_id):
        """Queues a paused job again."""
        return self._call(self.stub.ResumeJob, evo_pb2.JobRequest(id=job_id))

    def extend(self, job_id, generations=None, target_fitness=None, max_seconds=None):
        """Runs a job that its budget ended (SUCCEEDED) further: the budget fields given replace the job's, and
        it continues from its final state as if that had been its budget from the start (the record returned
        is QUEUED or RUNNING). None given: the server's INVALID_ARGUMENT."""
        budget = evo_pb2.Budget(generations=generations, target_fitness=target_fitness, max_seconds=max_seconds)
        return self._call(self.stub.ExtendJob, evo_pb2.ExtendJobRequest(id=job_id, budget=budget))

    def delete(self, job_id):
        """Deletes a finished job with its history, checkpoint and champions; returns its last record. Every
        later call that names it raises NOT_FOUND."""
        return self._call(self.stub.DeleteJob, evo_pb2.JobRequest(id=job_id))

    def archive(self, job_id):
        """Archives a finished job: it keeps all it holds, and list() leaves it out unless asked."""
        return self._call(self.stub.ArchiveJob, evo_pb2.ArchiveJobRequest(id=job_id, archived=True))

    def unarchive(self, job_id):
        """Takes a job out of the archive: list() shows it again."""
        return self._call(self.stub.ArchiveJob, evo_pb2.ArchiveJobRequest(id=job_id, archived=False))

    def update_labels(self, job_id, set=None, remove=()):
        """Sets the labels of `set` (a dict) and removes the keys of `remove` (a list) on a job in any state;
        returns its record, whose spec.labels are the labels it then has. Neither given raises ValueError."""
        if isinstance(remove, str):
            raise ValueError(f"remove is a list of keys, not the string {remove!r}: remove=[{remove!r}]")
        if not set and not remove:
            raise ValueError("update_labels needs labels to set (set={key: value}) or keys to remove (remove=[key])")
        request = evo_pb2.UpdateJobLabelsRequest(id=job_id, set=set or {}, remove=remove)
        return self._call(self.stub.UpdateJobLabels, request)

    def server_info(self):
        """What the server is and holds (a ServerInfo)."""
        return self._call(self.stub.GetServerInfo, evo_pb2.GetServerInfoRequest())

    # --- generations ---

    def watch(self, job_id, from_generation=0):
        """The job's generation reports (GenerationReport) from `from_generation` on, stored ones first, then
        live; the iterator ends when the job reaches a final state (get() then tells which).

        A stream that breaks (evod restarted, the network) is reconnected from the report after the last one
        yielded, so that none is missed or repeated; EvoError once WATCH_RECONNECT_ATTEMPTS fail in a row.
        """
        next_generation = from_generation
        connected = False  # a stream that never opened is not retried: the address or the id is wrong
        failures = 0
        delay = WATCH_FIRST_DELAY_SECONDS
        while True:
            final = False
            progressed = False
            stream = self.stub.WatchJob(evo_pb2.WatchJobRequest(id=job_id, from_generation=next_generation))
            try:
                for event in stream:
                    connected = True
                    if event.HasField("job"):
                        final = event.job.state in _FINAL_STATES
                    else:
                        next_generation = event.report.generation + 1
                        progressed = True
                        yield event.report
                if final:
                    return
                broken = EvoError(grpc.StatusCode.UNAVAILABLE, f"the watch stream of {job_id} kept ending "
                                  f"before the job did ({WATCH_RECONNECT_ATTEMPTS} reconnections)")
            except grpc.RpcError as e:
                broken = EvoError(e.code(), e.details())
                if not connected or e.code() not in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.CANCELLED):
                    raise broken from None
            finally:
                stream.cancel()
            if progressed:
                failures = 0
                delay = WATCH_FIRST_DELAY_SECONDS
            failures += 1
            if failures > WATCH_RECONNECT_ATTEMPTS:
                raise broken
            time.sleep(delay)
            delay = min(delay * 2, WATCH_MAX_DELAY_SECONDS)

    def history(self, job_id, from_generation=0):
        """The job's stored generation reports from `from_generation` on, one dict per generation with every
        field of GenerationReport by name (generation, max, mean, best_ever, elapsed_seconds, ...)."""
        request = evo_pb2.GetHistoryRequest(id=job_id, from_generation=from_generation)
        rows = []
        while True:
            page = self._call(self.stub.GetHistory, request)
            rows.extend(_row(report) for report in page.reports)
            # a page that says there is more but moves nothing forward would loop for ever
            if not page.more_available or page.next_generation <= request.from_generation:
                return rows
            request.from_generation = page.next_generation

    def history_frame(self, job_id, from_generation=0):
        """history() as a pandas DataFrame indexed by generation."""
        try:
            import pandas
        except ImportError:
            raise ImportError("history_frame needs pandas (Debian: apt-get install python3-pandas); "
                              "history() gives the same rows as dicts") from None
        return pandas.DataFrame(self.history(job_id, from_generation)).set_index("generation")

    # --- champions ---

    def download_champion(self, job_id, path, generation=None):
        """Downloads the job's champion file (the latest, or as of `generation`) and writes it to `path` once
        its size and SHA-256 match the server's header, atomically (a temporary file, fsync, rename); on any
        failure `path` is left as it was. Returns the ChampionHeader."""
        request = evo_pb2.DownloadChampionRequest(id=job_id, generation=generation)
        header = None
        data = bytearray()
        stream = self.stub.DownloadChampion(request)
        try:
            for chunk in stream:
                if chunk.HasField("header"):
                    header = chunk.header
                elif header is None:
                    raise EvoError(grpc.StatusCode.INTERNAL, "the server sent data before the champion header")
                else:
                    data += chunk.data
        except grpc.RpcError as e:
            raise EvoError(e.code(), e.details()) from None
        finally:
            stream.cancel()
        if header is None:
            raise EvoError(grpc.StatusCode.INTERNAL, "the champion stream ended without a header")
        sha256 = hashlib.sha256(data).hexdigest()
        if len(data) != header.total_bytes or sha256 != header.sha256:
            raise EvoError(grpc.StatusCode.DATA_LOSS,
                           f"received {len(data)} bytes with SHA-256 {sha256} but the server announced "
                           f"{header.total_bytes} bytes with SHA-256 {header.sha256}; {path} not written "
                           "(download again)")
        _write_file_atomically(path, data)
        return header


def _write_file_atomically(path, data):
    """Replaces `path` with `data`: a temporary file in its directory, written, fsynced and renamed over it."""
    directory = os.path.dirname(os.path.abspath(path))
    fd, temporary = tempfile.mkstemp(dir=directory, prefix=".evo-", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(temporary, path)
    except BaseException:
        os.unlink(temporary)
        raise
    directory_fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(directory_fd)
    finally:
        os.close(directory_fd)
