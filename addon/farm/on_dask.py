"""``validate --dask ADDRESS``: the per-file tasks on a Dask cluster.

dask[distributed] is optional (not in the extension): it is imported here, when asked
for. Each task imports bpy itself, on the worker thread that runs it: bpy imported in
one thread and used in another crashes, and so does importing it through ``client.run``
or a worker plugin. So workers need one thread each (``dask worker ADDRESS --nthreads
1``), bpy, and this repository importable (started from its root, or with it on
PYTHONPATH), and they see the files and output folders at the paths given here (made
absolute here, since a worker runs in a folder of its own). The scheduler needs none of
the add-on: the function it is sent goes by value, each task as bytes.

A worker that dies on a file (Blender crashing) takes its task with it; the scheduler
tries the task elsewhere up to its allowed failures and then gives it up, and may give up
a task that was only waiting on the same worker. Every task given up is tried once more,
alone, after the others, so that a file is only blamed for its own crash.

An address is refused in one line before any Client is made (a Client that fails half-way
hangs its process for 20 s more, then prints a traceback): one that is blank or whose
scheme cannot work here (ucx://, tls:// without Dask's TLS settings), and one where no
Dask scheduler answers within CONNECT_TIMEOUT_S (nothing listening, a web server, a
worker).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import pickle
import re
import shlex
import uuid
from collections.abc import Callable

from ..analytic.inputs import InputError
from ..outputs.request import Task
from .local import Progress, crashed, run_task

CONNECT_TIMEOUT_S = 10
NETWORK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")  # inproc:// is one process's own


def validate_on_worker(task: Task) -> tuple[dict, float]:
    """On a worker: one file's report and the seconds taken (bpy imported in this task's
    own thread, the worker's only one)."""
    return run_task(task)


def run_pickled(payload: bytes) -> tuple[dict, float]:
    """On a worker: the task as the command line pickled it."""
    return validate_on_worker(pickle.loads(payload))


def _sent_by_value(module: str) -> Callable[[bytes], tuple[dict, float]]:
    """The function the cluster runs: cloudpickle sends a nested function by value, and the
    task as bytes, so that the scheduler (which unpickles the tasks it is given) needs
    none of the add-on; the worker imports it when the task runs."""

    def validate(payload: bytes) -> tuple[dict, float]:
        import importlib

        return importlib.import_module(module).run_pickled(payload)

    return validate


def absolute(task: Task) -> Task:
    """The task with its paths made absolute against this process's folder."""

    def here(path: str | None) -> str | None:
        return os.path.abspath(path) if path else path

    options = dataclasses.replace(task.options, rays=here(task.options.rays))
    return dataclasses.replace(
        task,
        file=here(task.file),
        report=here(task.report),
        images=here(task.images),
        save=here(task.save),
        options=options,
    )


def run_on_dask(
    tasks: list[Task], address: str, progress: Callable[[str], None] | None = None
) -> list[dict]:
    """Every task's report, in the tasks' order, run on the cluster at ``address``."""
    security = _check_address(address)
    from distributed import Client, as_completed
    from distributed.scheduler import KilledWorker

    for name in ("distributed", "distributed.client"):  # what it says is the cluster's
        logging.getLogger(name).setLevel(logging.CRITICAL)
    _check_scheduler(address, security)
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False, security=security)
    except (OSError, TimeoutError, ValueError) as err:
        raise InputError(f"cannot reach the Dask scheduler at {address}: {_line(err)}") from None
    with client:
        _check_workers(client, address)
        state = Progress(tasks, progress)
        remote = [absolute(t) for t in tasks]
        run_id, validate = uuid.uuid4().hex[:12], _sent_by_value(__name__)
        index: dict[str, int] = {}

        def submit(i: int, attempt: int):
            key = f"analytic-raycast-{run_id}-{i}-{attempt}"
            index[key] = i
            return client.submit(validate, pickle.dumps(remote[i]), key=key, pure=False)

        given_up = []
        for future in as_completed([submit(i, 0) for i in range(len(tasks))], loop=client.loop):
            i = index[future.key]
            try:
                state.finished(i, *_result(future))
            except KilledWorker:
                given_up.append(i)
            future.release()  # its result is here: a worker dying later must not rerun it
        for i in given_up:
            future = submit(i, 1)
            try:
                state.finished(i, *_result(future))
            except KilledWorker:
                state.finished(i, crashed(tasks[i].file), 0.0)
            future.release()
    return state.reports


def _check_address(address: str):
    """The Security to connect with; InputError unless ``address`` reads as a scheduler's
    that this Dask can reach by its scheme (a half-made Client would hang, or time out
    with a traceback). Asks no network."""
    shown = _shown(address)
    if not address or re.search(r"\s", address) or not address.isprintable():
        what = "it is blank" if not address.strip() else "it holds blanks or control characters"
        raise InputError(
            f"--dask {shown}: not a scheduler address ({what}); e.g. tcp://127.0.0.1:8786"
        )
    try:
        import distributed
        from distributed.comm.addressing import parse_address, parse_host_port
        from distributed.comm.registry import get_backend
        from distributed.security import Security
    except ImportError:
        raise InputError(
            "--dask needs dask[distributed]: pip install 'dask[distributed]'"
        ) from None
    try:
        scheme, location = parse_address(address)
        if scheme not in NETWORK_SCHEMES + ("ucx",):
            raise ValueError(f"{scheme}:// is not one of {', '.join(NETWORK_SCHEMES)}")
        parse_host_port(location)
        get_backend(scheme)
    except (ValueError, ImportError) as err:
        raise InputError(
            f"--dask {shown}: not a scheduler address ({_line(err)}); e.g. tcp://127.0.0.1:8786"
        ) from None
    if scheme == "ucx":  # its connector cannot be made: each Client hangs, then times out
        raise InputError(
            f"--dask {shown}: distributed {distributed.__version__} has no ucx:// (UCX-Py "
            "support was removed from it); give the scheduler's tcp:// address"
        )
    try:  # the TLS settings of Dask's configuration, if any
        security = Security()
        tls = security.get_connection_args("client")["ssl_context"]
    except (OSError, ValueError, TypeError) as err:  # ssl.SSLError is an OSError
        raise InputError(
            f"--dask {shown}: Dask's TLS settings cannot be used: {_line(err)}"
        ) from None
    if scheme in ("tls", "wss") and tls is None:
        raise InputError(
            f"--dask {shown}: {scheme}:// needs Dask's TLS settings, and they are not set "
            "(distributed.comm.tls.ca-file and .client.cert, .client.key: e.g. "
            "DASK_DISTRIBUTED__COMM__TLS__CA_FILE ...)"
        )
    return security


def _check_scheduler(address: str, security) -> None:
    """InputError unless a Dask scheduler answers at ``address`` within CONNECT_TIMEOUT_S.
    The Client bounds its connection but not the handshake after it, so a port that
    accepts and never answers (a web server, for tcp://) would hang it: this connects and
    asks the peer who it is under a deadline of its own, before the Client is made."""
    import asyncio

    from distributed.comm import connect

    async def identity():
        comm = await connect(
            address, timeout=CONNECT_TIMEOUT_S, **security.get_connection_args("client")
        )
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    not_dask = f"{address} is not a Dask scheduler"
    try:  # a second more than connect's own timeout, which says why it could not connect
        answer = asyncio.run(asyncio.wait_for(identity(), CONNECT_TIMEOUT_S + 1))
    except OSError as err:  # TimeoutError too
        silent = isinstance(err, TimeoutError) or isinstance(err.__cause__, TimeoutError)
        unreachable = _unreachable(address)
        if unreachable:
            raise InputError(
                f"cannot reach the Dask scheduler at {address}: {unreachable} (tried for "
                f"{CONNECT_TIMEOUT_S} s)"
            ) from None
        if silent:
            raise InputError(
                f"{not_dask}: it took the connection but gave no Dask answer in "
                f"{CONNECT_TIMEOUT_S} s"
            ) from None
        raise InputError(  # it hung up: not Dask, or TLS that does not fit
            f"{not_dask}, or not one this Dask can talk to: {_line(err)}"
        ) from None
    except Exception as err:  # an answer that is no Dask message (msgpack's, tornado's ...)
        raise InputError(f"{not_dask}: its answer is no Dask message ({_line(err)})") from None
    kind = answer.get("type") if isinstance(answer, dict) else None
    if not (isinstance(kind, str) and kind.endswith("Scheduler")):
        raise InputError(f"{not_dask}: it says it is a {kind or 'stranger'}")


def _unreachable(address: str) -> str | None:
    """Why nothing takes a TCP connection at ``address``, None if something does (asked
    once Dask's connection failed, to say which way)."""
    import socket

    from distributed.comm import parse_address, parse_host_port

    try:
        with socket.create_connection(parse_host_port(parse_address(address)[1]), timeout=2):
            return None
    except OSError as err:
        return _line(err)


def _shown(address: str) -> str:
    """The address as one would type it, quoted when blank or odd, on one line."""
    return shlex.quote(address) if address.isprintable() else repr(address)


def _line(err: BaseException) -> str:
    """An error's message on one line."""
    return " ".join(str(err).split()) or type(err).__name__


def _check_workers(client, address: str) -> None:
    """InputError unless the cluster has workers, each of one thread."""
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except TimeoutError:
        raise InputError(f"the Dask cluster at {address} has no workers") from None
    workers = client.scheduler_info(n_workers=-1)["workers"]
    for name, worker in sorted(workers.items()):
        if worker["nthreads"] != 1:
            raise InputError(
                f"--dask needs workers of one thread each (bpy is not thread-safe): {name} has "
                f"{worker['nthreads']}; start them with `dask worker {address} --nthreads 1`"
            )


def _result(future) -> tuple[dict, float]:
    """The task's result; a worker that cannot run the add-on at all, or a cluster that
    went away, is bad input (the reports already written stay)."""
    from distributed.utils import CancelledError

    try:
        return future.result()
    except CancelledError as err:
        raise InputError(f"the Dask cluster dropped the run: {str(err).splitlines()[0]}") from None
    except ImportError as err:
        raise InputError(
            f"a Dask worker cannot run the check: {err} (workers need bpy, and this "
            "repository on their path)"
        ) from None
