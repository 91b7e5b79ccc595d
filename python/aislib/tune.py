"""Hyperparameter search over an experiment's ``tune:`` block, on Optuna (docs/tuning.md).

    python3 -m aislib.tune experiments/tune_sota.yaml --trials 50 --jobs 2 [--storage URL]
    ais tune experiments/tune_sota.yaml --trials 50 --jobs 2          # the same: hands over here

The block is read and validated by the C++ library (aislib.train.read_tune: every problem at
once, exit 4). One Optuna study per tuned variant, in an RDB storage (by default an SQLite file in
the experiment's runs folder). Each trial is an ordinary run directory trained by ``ais train``
with the sampled overrides; the validation scores of its metrics.jsonl reach the pruner as
training goes, and a pruned trial's process is stopped.

A search stopped in any way (Ctrl-C, SIGKILL of this driver) resumes where it stopped when the
same command runs again: a trial left RUNNING by a dead driver is continued in its own run
directory (``ais train --resume``, bit for bit), under its own trial number, so no trial is lost
or counted twice. Several drivers (on several nodes) may share a study through --storage.
"""
import argparse
import ctypes
import datetime
import fcntl
import json
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import warnings

# Seconds between a running trial's heartbeats in the storage; a trial whose driver runs on
# another host is taken over once its heartbeat is older than the grace period.
HEARTBEAT_S = 10
GRACE_S = 60
POLL_S = 0.5
CLAIM_CHECK_S = 2.0
OWNER_ATTR = "aislib_owner"  # system attr: the driver that runs a trial (host, pid, start time)

_EXIT_CODES = (("UsageError", 2), ("ParseError", 3), ("ConfigError", 4), ("DataError", 5),
               ("CheckpointError", 6), ("IoError", 7))


def exit_code(error) -> int:
    """The CLI's exit code of an aislib error (docs/architecture.md)."""
    import aislib
    for name, code in _EXIT_CODES:
        if isinstance(error, getattr(aislib, name)):
            return code
    return 1


def _process_start(pid: int):
    """The start time of a process (clock ticks since boot), to tell a reused pid; None if gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return int(f.read().rsplit(")", 1)[1].split()[19])
    except (OSError, IndexError, ValueError):
        return None


def _me() -> dict:
    return {"host": socket.gethostname(), "pid": os.getpid(), "start": _process_start(os.getpid())}


def _owner_alive(owner) -> bool:
    """Whether the driver named by a trial's owner attr still runs (only known on its own host)."""
    if not owner or owner.get("host") != socket.gethostname():
        return True  # another host: decided by the heartbeat
    return _process_start(int(owner["pid"])) == owner.get("start")


_libc = ctypes.CDLL(None, use_errno=True)


def _die_with_parent():
    # PR_SET_PDEATHSIG: the trainer gets SIGTERM (it saves a checkpoint) when the driver thread
    # that started it dies, e.g. when the driver is killed with SIGKILL.
    _libc.prctl(1, signal.SIGTERM)


def _wait_for_free_lock(run_dir: pathlib.Path, timeout: float = 300):
    """Waits until no process holds run_dir/lock (a trainer of a killed driver saving its
    checkpoint before it exits)."""
    lock = run_dir / "lock"
    if not lock.exists():
        return
    deadline = time.monotonic() + timeout
    with open(lock, "a") as f:
        while True:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                fcntl.flock(f, fcntl.LOCK_UN)
                return
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"{run_dir} stays locked by another trainer")
                time.sleep(POLL_S)


def read_metrics(path: pathlib.Path):
    """The records of a metrics.jsonl (a line being written is skipped)."""
    out = []
    try:
        text = path.read_text()
    except FileNotFoundError:
        return out
    for line in text.splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            break
    return out


def validation_scores(records, metric: str):
    """(step, score) of each validation in a run's metrics records."""
    key = "val_" + metric
    return [(int(r["step"]), float(r[key])) for r in records if key in r]


def objective_value(scores, direction: str) -> float:
    values = [v for _, v in scores]
    return min(values) if direction == "minimize" else max(values)


def param_text(param, value) -> str:
    """A sampled value as the override's YAML text (floats round-trip exactly)."""
    if param.type == "float":
        return repr(float(value))
    if param.type == "int":
        return str(int(value))
    return value  # categorical: the choice's YAML text itself


def suggest(trial, param):
    if param.type == "float":
        return trial.suggest_float(param.key, param.low, param.high, log=param.log,
                                   step=param.step if param.step > 0 else None)
    if param.type == "int":
        return trial.suggest_int(param.key, int(param.low), int(param.high),
                                 step=int(param.step) if param.step > 0 else 1, log=param.log)
    return trial.suggest_categorical(param.key, list(param.choices))


def default_ais() -> str:
    """$AIS_BINARY, else the ais of the build this package lies in (build/python/aislib ->
    build/apps/ais), else ais on PATH."""
    if os.environ.get("AIS_BINARY"):
        return os.environ["AIS_BINARY"]
    built = pathlib.Path(__file__).resolve().parents[2] / "apps" / "ais"
    return str(built) if built.is_file() else (shutil.which("ais") or "ais")


class Search:
    """The studies of one tune spec in one storage, run by `jobs` worker threads each."""

    def __init__(self, spec, *, runs_dir="runs", results_dir="results", storage=None, jobs=1,
                 trials=None, ais=None, variants=None, quiet=False, command=None):
        import optuna
        self.optuna = optuna
        # Optuna 3.1 warns that heartbeats are meant for Study.optimize (this driver records
        # them itself, for its ask-and-tell trials) and that heartbeats and plots are experimental.
        warnings.filterwarnings("ignore", message="Heartbeat of storage is supposed to be used")
        warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
        if quiet:
            optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.spec = spec
        self.jobs = max(1, int(jobs))
        self.trials = int(trials) if trials else int(spec.trials)
        self.quiet = quiet
        self.root = pathlib.Path(runs_dir) / spec.name / spec.scale / "tune"
        self.results_dir = pathlib.Path(results_dir)
        self.ais = str(ais or default_ais())
        self.command = command or "python3 -m aislib.tune " + " ".join(sys.argv[1:])
        self.root.mkdir(parents=True, exist_ok=True)
        if storage is None:
            storage = f"sqlite:///{(self.root / 'study.db').resolve()}"
        self.storage_url = storage
        engine = {"connect_args": {"timeout": 120}} if storage.startswith("sqlite") else {}
        self.storage = optuna.storages.RDBStorage(storage, heartbeat_interval=HEARTBEAT_S,
                                                  grace_period=GRACE_S, engine_kwargs=engine)
        studies = {s.variant: s for s in spec.studies}
        if variants:
            unknown = [v for v in variants if v not in studies]
            if unknown:
                import aislib
                raise aislib.UsageError(f"--variant {', '.join(unknown)}: not tuned "
                                        f"(tuned: {', '.join(studies)})")
            self.studies = [studies[v] for v in variants]
        else:
            self.studies = list(spec.studies)
        self.lock = threading.Lock()
        self.stopping = threading.Event()
        self.children = set()
        self.claimed = set()  # trial ids this process runs

    # --- the studies ----------------------------------------------------------------------------

    def study_name(self, variant: str) -> str:
        return f"{self.spec.name}-{self.spec.scale}-{variant}"

    def _sampler(self, offset: int):
        s = self.spec
        # Offset by the trials already in the study, so that a resumed driver does not draw its
        # first points again.
        seed = int(s.sampler_seed) + offset
        if s.sampler == "random":
            return self.optuna.samplers.RandomSampler(seed=seed)
        return self.optuna.samplers.TPESampler(seed=seed,
                                               n_startup_trials=int(s.sampler_startup_trials))

    def _pruner(self):
        s = self.spec
        if s.pruner == "none":
            return self.optuna.pruners.NopPruner()
        return self.optuna.pruners.MedianPruner(n_startup_trials=int(s.pruner_startup_trials),
                                                n_warmup_steps=int(s.pruner_warmup_steps))

    def open_study(self, variant: str):
        study = self.optuna.create_study(storage=self.storage, study_name=self.study_name(variant),
                                         direction=self.spec.direction, load_if_exists=True,
                                         pruner=self._pruner())
        study.sampler = self._sampler(len(study.get_trials(deepcopy=False)))
        study.set_user_attr("experiment", self.spec.source)
        study.set_user_attr("metric", self.spec.metric)
        return study

    # --- trials ---------------------------------------------------------------------------------

    def _stale(self, study):
        """RUNNING trials of a dead driver: on this host its process is gone, elsewhere its
        heartbeat is older than the grace period."""
        TrialState = self.optuna.trial.TrialState
        stale_by_heartbeat = set(self.storage._get_stale_trial_ids(study._study_id))
        out = []
        for t in self.storage.get_all_trials(study._study_id, states=(TrialState.RUNNING,)):
            if t._trial_id in self.claimed:
                continue
            owner = t.system_attrs.get(OWNER_ATTR)
            if owner is None:
                # Asked by a driver that died before it stamped the trial (or is stamping it now).
                started = t.datetime_start or datetime.datetime.now()
                if (datetime.datetime.now() - started).total_seconds() > GRACE_S:
                    out.append(t)
            elif not _owner_alive(owner) or t._trial_id in stale_by_heartbeat:
                out.append(t)
        return out

    def _claim(self, trial_id: int):
        self.storage.set_trial_system_attr(trial_id, OWNER_ATTR, _me())
        self.storage.record_heartbeat(trial_id)
        self.claimed.add(trial_id)

    def _claim_stale(self, trial_id: int) -> bool:
        """Claims a dead driver's trial; False if another driver claimed it too and won. The
        last claim written wins: each claimant reads the owner back a moment later, so two
        drivers that restart together never both continue a trial."""
        self._claim(trial_id)
        time.sleep(CLAIM_CHECK_S)
        if self.storage.get_trial(trial_id).system_attrs.get(OWNER_ATTR) == _me():
            return True
        self.claimed.discard(trial_id)
        return False

    def next_trial(self, study, tuned):
        """(trial, overrides, run directory, resumed) of the next trial to run, or None when the
        study holds its number of trials and none is left to continue."""
        with self.lock:
            if self.stopping.is_set():
                return None
            resumed = next((t for t in self._stale(study) if self._claim_stale(t._trial_id)), None)
            if resumed is not None:
                trial = self.optuna.trial.Trial(study, resumed._trial_id)
            elif len(self.storage.get_all_trials(study._study_id, deepcopy=False)) >= self.trials:
                return None
            else:
                trial = study.ask()
                self._claim(trial._trial_id)
            # A continued trial gives back its own values (Optuna keeps them); one its driver
            # left before every parameter was drawn draws the rest.
            params = [f"{p.key}={param_text(p, suggest(trial, p))}" for p in tuned.space]
            attrs = trial.user_attrs
            params = list(attrs.get("overrides", params))
            run_dir = attrs.get("run_dir", str(self.root / tuned.variant / f"trial_{trial.number:04d}"))
            trial.set_user_attr("overrides", params)
            trial.set_user_attr("run_dir", run_dir)
            return trial, params, run_dir, resumed is not None

    def run_trial(self, study, tuned, trial, params, run_dir, resumed):
        TrialState = self.optuna.trial.TrialState
        run_dir = pathlib.Path(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        name = f"{self.spec.name}/tune/{tuned.variant}/trial_{trial.number:04d}"
        config = self.spec.trial_config(tuned.variant, params, name).to_json()
        if int(config["train"]["threads"]) == 0 and self.jobs > 1:
            # "All cores" per trial would oversubscribe; the share is part of the trial's
            # overrides, so that best.yaml trains it the same way.
            threads = max(1, (os.cpu_count() or 1) // self.jobs)
            params = params + [f"train.threads={threads}"]
            trial.set_user_attr("overrides", params)
            config = self.spec.trial_config(tuned.variant, params, name).to_json()
        (run_dir / "trial.json").write_text(json.dumps(config, indent=1) + "\n")
        last_step = int(config["train"]["steps"])
        _wait_for_free_lock(run_dir)
        frozen = self.storage.get_trial(trial._trial_id)
        reported = set(frozen.intermediate_values)
        log = open(run_dir / "train.log", "a")
        cmd = [self.ais, "train", "--config", str(run_dir / "trial.json"), "--run-dir", str(run_dir),
               "--resume", "--quiet"]
        env = dict(os.environ, AISLIB_LOG=os.environ.get("AISLIB_LOG", "warn"))
        with self.lock:
            if self.stopping.is_set():
                log.close()
                return
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                    preexec_fn=_die_with_parent)
            self.children.add(proc)
        self.say(f"{study.study_name} trial {trial.number}{' (resumed)' if resumed else ''}: "
                 + " ".join(params))
        pruned = False
        last_beat = time.monotonic()
        try:
            while True:
                rc = proc.poll()
                scores = validation_scores(read_metrics(run_dir / "metrics.jsonl"), self.spec.metric)
                for step, value in scores:
                    if step in reported:
                        continue
                    trial.report(value, step)
                    reported.add(step)
                    # The last validation ends the run anyway: it completes the trial.
                    if not pruned and rc is None and step < last_step and trial.should_prune():
                        pruned = True
                        proc.terminate()  # the trainer saves a checkpoint and exits
                if rc is not None:
                    break
                if time.monotonic() - last_beat > HEARTBEAT_S:
                    self.storage.record_heartbeat(trial._trial_id)
                    last_beat = time.monotonic()
                time.sleep(POLL_S)
        finally:
            with self.lock:
                self.children.discard(proc)
            log.close()
        if self.stopping.is_set() and not pruned:
            return  # left RUNNING: the next driver continues it
        scores = validation_scores(read_metrics(run_dir / "metrics.jsonl"), self.spec.metric)
        if pruned:
            study.tell(trial, state=TrialState.PRUNED)
            self.say(f"{study.study_name} trial {trial.number}: pruned at step {max(reported)}")
        elif rc == 0 and scores:
            value = objective_value(scores, self.spec.direction)
            trial.set_user_attr("best_step", [s for s, v in scores if v == value][0])
            study.tell(trial, value)
            self.say(f"{study.study_name} trial {trial.number}: {self.spec.metric} {value:.6g}")
        else:
            tail = (run_dir / "train.log").read_text()[-2000:]
            trial.set_user_attr("error", f"ais train exited {rc}: {tail}")
            study.tell(trial, state=TrialState.FAIL)
            self.say(f"{study.study_name} trial {trial.number}: failed (exit {rc}; {run_dir}/train.log)")
        self.claimed.discard(trial._trial_id)

    def worker(self, study, tuned, errors):
        try:
            while not self.stopping.is_set():
                nxt = self.next_trial(study, tuned)
                if nxt is None:
                    return
                self.run_trial(study, tuned, *nxt)
        except BaseException as e:  # noqa: B902 (re-raised by run())
            errors.append(e)
            self.stop()

    def stop(self):
        with self.lock:
            self.stopping.set()
            for p in self.children:
                p.terminate()

    def say(self, line: str):
        if not self.quiet:
            print(line, flush=True)

    def run(self):
        """Runs every study to its number of trials; returns {variant: study}."""
        out = {}
        for tuned in self.studies:
            study = self.open_study(tuned.variant)
            errors = []
            threads = [threading.Thread(target=self.worker, args=(study, tuned, errors), daemon=True)
                       for _ in range(self.jobs)]
            for t in threads:
                t.start()
            for t in threads:
                while t.is_alive():
                    t.join(0.5)
            if errors:
                raise errors[0]
            if self.stopping.is_set():
                break
            out[tuned.variant] = study
        return out


# --- results --------------------------------------------------------------------------------------

def _fmt(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def write_results(search: Search, studies: dict, provenance) -> pathlib.Path:
    """results/NAME-SCALE-tune.md, and beside it NAME-SCALE-tune/: best.yaml (an override file
    of `ais run`) and the PNG plots."""
    import aislib
    optuna = search.optuna
    TrialState = optuna.trial.TrialState
    spec = search.spec
    base = search.results_dir / f"{spec.name}-{spec.scale}-tune"
    base.mkdir(parents=True, exist_ok=True)
    md = [f"### {spec.name}: hyperparameter search ({spec.scale})", "",
          aislib._aislib.provenance_lines(provenance, "- ").rstrip(), "",
          f"Objective: validation {spec.metric} ({spec.direction}), every trial with train.seed = "
          f"{spec.seed}; sampler {spec.sampler} (seed {spec.sampler_seed}), pruner {spec.pruner}. "
          f"Storage: `{search.storage_url}`.", ""]
    best_variants = {}
    for variant, study in studies.items():
        trials = study.get_trials(deepcopy=False)
        done = [t for t in trials if t.state == TrialState.COMPLETE]
        pruned = [t for t in trials if t.state == TrialState.PRUNED]
        failed = [t for t in trials if t.state == TrialState.FAIL]
        md += [f"#### {variant}", "",
               f"{len(trials)} trials: {len(done)} complete, {len(pruned)} pruned, {len(failed)} failed. "
               + _pruning_saved(trials), ""]
        if not done:
            md += ["No trial completed.", ""]
            continue
        best = study.best_trial
        tuned = next(s for s in spec.studies if s.variant == variant)
        best_variants[variant] = spec.trial_overrides(variant, list(best.user_attrs["overrides"]))
        md += [f"Best: trial {best.number}, {spec.metric} {best.value!r} at step "
               f"{best.user_attrs.get('best_step')} (`{best.user_attrs['run_dir']}`).", "",
               "| parameter | value |", "|---|---|"]
        md += [f"| {k} | {_fmt(v)} |" for k, v in best.params.items()]
        keys = [p.key for p in tuned.space]
        ranked = sorted(done, key=lambda t: t.value, reverse=spec.direction == "maximize")[:10]
        md += ["", "Top 10:", "", "| trial | " + spec.metric + " | " + " | ".join(keys) + " |",
               "|---" * (len(keys) + 2) + "|"]
        md += [f"| {t.number} | {t.value:.6g} | " + " | ".join(_fmt(t.params.get(k)) for k in keys) + " |"
               for t in ranked]
        md += [""]
        try:
            importances = optuna.importance.get_param_importances(study)
        except (ValueError, RuntimeError, ImportError) as e:  # ImportError: no sklearn
            importances = None
            md += [f"Parameter importances: not available ({e}).", ""]
        if importances:
            md += ["Parameter importances (fANOVA):", "", "| parameter | importance |", "|---|---|"]
            md += [f"| {k} | {v:.3f} |" for k, v in importances.items()]
            md += [""]
        _plots(optuna, study, base, variant, importances is not None)
        md += [f"Plots: `{base}/history-{variant}.png`"
               + (f", `{base}/importances-{variant}.png`" if importances else "") + ".", ""]
    best_yaml = base / "best.yaml"
    lines = [f"# The best trial of each variant, written by: {search.command}",
             f"# Reuse: ais run {spec.source} {best_yaml}  (docs/tuning.md)",
             f"experiment.name: {spec.name}-tuned",
             f"experiment.scale: {spec.scale}",
             f"experiment.seeds: [{spec.seed}]",
             "experiment.variants:"]
    for variant, overrides in best_variants.items():
        lines.append(f"  {json.dumps(variant)}:")
        lines += [f"    - {json.dumps(o)}" for o in overrides]
    if not best_variants:
        lines[-1] += " {}"
    best_yaml.write_text("\n".join(lines) + "\n")
    md += [f"Best configurations: `{best_yaml}` (`ais run {spec.source} {best_yaml}`).", ""]
    out = search.results_dir / f"{spec.name}-{spec.scale}-tune.md"
    out.write_text("\n".join(md))
    return out


def _pruning_saved(trials) -> str:
    """The share of the training steps that pruning saved: those the pruned trials did not
    train, over what every trial would have trained without pruning."""
    planned = trained = 0
    for t in trials:
        run_dir = pathlib.Path(t.user_attrs.get("run_dir", ""))
        try:
            steps = int(json.loads((run_dir / "trial.json").read_text())["train"]["steps"])
        except (OSError, ValueError, KeyError):
            continue
        planned += steps
        reached = max(t.intermediate_values) if t.intermediate_values else 0
        trained += reached if t.state.name == "PRUNED" else steps
    if planned == 0:
        return ""
    return (f"Pruning saved {planned - trained} of {planned} training steps "
            f"({100.0 * (planned - trained) / planned:.1f} %).")


def _plots(optuna, study, base, variant, importances: bool):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    vis = optuna.visualization.matplotlib
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "experimental" warnings of optuna.visualization
        ax = vis.plot_optimization_history(study)
        ax.figure.savefig(base / f"history-{variant}.png", dpi=100, bbox_inches="tight")
        plt.close(ax.figure)
        if importances:
            ax = vis.plot_param_importances(study)
            ax.figure.savefig(base / f"importances-{variant}.png", dpi=100, bbox_inches="tight")
            plt.close(ax.figure)


# --- the command ----------------------------------------------------------------------------------

def parse_args(argv):
    p = argparse.ArgumentParser(prog="python3 -m aislib.tune", description=__doc__.split("\n")[0])
    p.add_argument("experiment", help="experiments/NAME.yaml with a tune: block")
    p.add_argument("overrides", nargs="*", help="scale=NAME, key.sub=value, tune.key=value, override files")
    p.add_argument("--trials", "-n", type=int, default=None, help="trials per study in all (default: tune.trials)")
    p.add_argument("--jobs", "-j", type=int, default=1, help="trials trained in parallel by this process")
    p.add_argument("--storage", default=None,
                   help="Optuna storage URL (default: sqlite:///RUNS/NAME/SCALE/tune/study.db)")
    p.add_argument("--runs-dir", default="runs")
    p.add_argument("--results-dir", default="results")
    p.add_argument("--variant", action="append", default=None, help="only this variant (repeatable)")
    p.add_argument("--ais", default=None,
                   help="the ais binary (default: $AIS_BINARY, else the build's, else ais on PATH)")
    p.add_argument("--command", default=None, help=argparse.SUPPRESS)  # ais tune's own command line
    p.add_argument("--quiet", "-q", action="store_true")
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    import aislib
    started = time.monotonic()
    try:
        spec = aislib.train.read_tune(args.experiment, args.overrides)
        search = Search(spec, runs_dir=args.runs_dir, results_dir=args.results_dir,
                        storage=args.storage, jobs=args.jobs, trials=args.trials, ais=args.ais,
                        variants=args.variant, quiet=args.quiet, command=args.command)
    except aislib.Error as e:
        print(f"error: {e}", file=sys.stderr)
        return exit_code(e)
    provenance = aislib._aislib.start_provenance(search.command)

    def on_signal(signum, frame):
        search.stop()
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        studies = search.run()
    except aislib.Error as e:
        print(f"error: {e}", file=sys.stderr)
        return exit_code(e)
    if search.stopping.is_set():
        print("search interrupted; run the same command again to resume it", file=sys.stderr)
        return 130
    provenance.wall_seconds = time.monotonic() - started
    provenance.load_end = aislib._aislib.load_average()
    out = write_results(search, studies, provenance)
    print(f"written: {out}, {out.with_suffix('')}/best.yaml")
    return 0


if __name__ == "__main__":
    sys.exit(main())
