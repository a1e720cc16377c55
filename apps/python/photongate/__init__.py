"""photongate from Python: run a pipeline or one stage with a config dict, and read cubes,
detections files and reports into numpy arrays and dicts (docs/python.md).

Every function runs the photongate command of the same name in this process, through the code
the command-line tool runs, so the keys, the checks and the messages are the CLI's; an error is
raised as UsageError, ConfigError, InputError or ExternalError (all PhotongateError).

A config given as a dict is written as JSON next to the output (``OUTPUT.scene.json``,
``OUTDIR.pipeline.json``, ``OUTDIR.study.json``, ...), where it stays as the record of what was run; relative paths in
it are taken from the current directory, as in Python, and written into it as absolute paths
where a key names a file (``path``, ``scene``, ``detector``, ``truth``) .

    import photongate as pg
    result = pg.run({"scene": "scene.json", "detector": "det.json"}, "out/run1")
    print(result["report"]["rmse_m"], result["manifest"]["error_budget"]["predicted_rmse_m"])
    cube = pg.read_cube("out/run1/cube.h5")     # dict of numpy arrays
"""
import json
import os

from . import _native
from ._native import (PhotongateError, UsageError, ConfigError, InputError, ExternalError,  # noqa: F401
                      read_cube, read_detections)

__version__ = _native.__version__
# The runs a study starts, and the stage keys' hash of the program, need the photongate binary:
# in this process /proc/self/exe is the Python interpreter (apps/pipeline/hash.h).
os.environ.setdefault("PHOTONGATE_BINARY", _native.binary_path)
__all__ = ["run", "simulate", "detect", "points", "dem", "compare", "survey", "study", "replicate", "validate",
           "info", "command", "read_cube", "read_detections", "read_report", "read_json",
           "PhotongateError", "UsageError", "ConfigError", "InputError", "ExternalError"]

# Keys whose string values are files: made absolute when a dict config is written out.
_PATH_KEYS = {"path", "scene", "detector", "pipeline", "truth", "truth_dtm", "dtm"}


def _absolute_paths(node):
    if isinstance(node, dict):
        return {k: (os.path.abspath(v) if k in _PATH_KEYS and isinstance(v, str) and not os.path.isabs(v)
                    else _absolute_paths(v)) for k, v in node.items()}
    if isinstance(node, list):
        return [_absolute_paths(v) for v in node]
    return node


def _config_file(config, where):
    """A path for a config given as a path or a dict (written to `where`)."""
    if isinstance(config, (str, os.PathLike)):
        return os.fspath(config)
    if not isinstance(config, dict):
        raise UsageError(f"usage error: a config is a dict or a path, not {type(config).__name__}")
    os.makedirs(os.path.dirname(os.path.abspath(where)), exist_ok=True)
    with open(where, "w") as f:
        json.dump(_absolute_paths(config), f, indent=2)
    return where


def _options(set=None, seed=None, threads=None, quiet=True, overwrite=False, log_file=None, **flags):
    args = []
    for s in set or []:
        args += ["--set", s]
    if seed is not None:
        args += ["--seed", str(seed)]
    if threads is not None:
        args += ["--threads", str(threads)]
    if quiet:
        args.append("-q")
    if overwrite:
        args.append("--overwrite")
    if log_file:
        args += ["--log-file", os.fspath(log_file)]
    for name, value in flags.items():
        flag = "--" + name.replace("_", "-")
        if value is True:
            args.append(flag)
        elif value is False or value is None:
            continue
        elif isinstance(value, (list, tuple)):
            for v in value:
                args += [flag, str(v)]
        else:
            args += [flag, os.fspath(value) if isinstance(value, os.PathLike) else str(value)]
    return args


def command(*args):
    """Runs ``photongate ARGS...`` as given (strings); returns the exit status."""
    return _native.run_command_line([os.fspath(a) if isinstance(a, os.PathLike) else str(a) for a in args])


def read_json(path):
    with open(path) as f:
        return json.load(f)


def read_report(path):
    """A run's report (``OUTDIR/report/report.json`` or that file itself) as a dict."""
    path = os.fspath(path)
    if os.path.isdir(path):
        path = os.path.join(path, "report", "report.json")
    return read_json(path)


def run(pipeline, output, **options):
    """``photongate run``: the whole chain into the directory `output`. Returns
    {"report": report.json as a dict (None without a truth DEM), "manifest": manifest.json,
    "page": the path of report.html}: the accuracy figures are in the report (rmse_m, bias_m,
    nmad_m, ...), the error budget, the stage times and the calibration in the manifest. Options
    as the CLI's: set=[...], seed, threads, cache, force, figures="svg,pdf", quiet, log_file."""
    output = os.fspath(output)
    path = _config_file(pipeline, output.rstrip("/") + ".pipeline.json")
    command("run", path, "-o", output, *_options(**options))
    report = os.path.join(output, "report", "report.json")
    return {"report": read_json(report) if os.path.exists(report) else None,
            "manifest": read_json(os.path.join(output, "manifest.json")),
            "page": os.path.join(output, "report.html")}


def simulate(scene, output, **options):
    """``photongate simulate``: the cube `output`; returns read_cube(output) if asked
    (read=True), else the output path."""
    read = options.pop("read", False)
    output = os.fspath(output)
    command("simulate", _config_file(scene, output + ".scene.json"), "-o", output, *_options(**options))
    return read_cube(output) if read else output


def detect(cube, detector, output, **options):
    """``photongate detect``: the detections file `output` from `cube`."""
    read = options.pop("read", False)
    output = os.fspath(output)
    command("detect", os.fspath(cube), "--detector", _config_file(detector, output + ".detector.json"), "-o", output,
            *_options(**options))
    return read_detections(output) if read else output


def points(detections, output, **options):
    """``photongate points``: the LAS file `output`; options as the CLI's flags
    (crs="EPSG:32617", signal_only=True, denoise_auto=True, ground=True, ...)."""
    output = os.fspath(output)
    command("points", os.fspath(detections), "-o", output, *_options(**options))
    return read_json(output + ".json")


def dem(las, output, **options):
    """``photongate dem``: the DEM GeoTIFF `output` from a LAS file."""
    output = os.fspath(output)
    command("dem", os.fspath(las), "-o", output, *_options(**options))
    return output


def compare(dem_path, truth, output, **options):
    """``photongate compare``: the accuracy report of `dem_path` against `truth` in `output`."""
    output = os.fspath(output)
    command("compare", os.fspath(dem_path), "--truth", os.fspath(truth), "-o", output, *_options(**options))
    return read_report(os.path.join(output, "report.json")) if os.path.exists(os.path.join(output, "report.json")) else output


def survey(scene, detector, output, **options):
    """``photongate survey``: simulate, detect and points in one pass to the LAS file `output`."""
    output = os.fspath(output)
    command("survey", _config_file(scene, output + ".scene.json"), "--detector",
            _config_file(detector, output + ".detector.json"), "-o", output, *_options(**options))
    return read_json(output + ".json")


def study(study_config, output, **options):
    """``photongate study``: a parameter sweep into `output`; returns results.csv as a list of
    dicts (numbers as floats where they parse)."""
    import csv
    output = os.fspath(output)
    command("study", _config_file(study_config, output.rstrip("/") + ".study.json"), "-o", output, *_options(**options))
    rows = []
    with open(os.path.join(output, "results.csv")) as f:
        for row in csv.DictReader(f):
            for k, v in row.items():
                try:
                    row[k] = float(v)
                except (TypeError, ValueError):
                    pass
            rows.append(row)
    return rows


def replicate(las, output, **options):
    """``photongate replicate``: a real LAS file replicated; returns the replicate report."""
    output = os.fspath(output)
    command("replicate", os.fspath(las), "-o", output, *_options(**options))
    return read_json(os.path.join(output, "replicate_report.json"))


def validate(scene, **options):
    """``photongate validate``: raises ConfigError or InputError if the scene would not run."""
    path = scene if not isinstance(scene, dict) else _config_file(scene, os.path.abspath("validate.scene.json"))
    command("validate", os.fspath(path), *_options(**options))


def info(path):
    """``photongate info`` printed to stdout."""
    command("info", os.fspath(path))
