"""The named pipeline stages, each adding its stage and file context to errors.

``load_model`` (model) -> ``analyze`` (analysis) -> ``synthesize`` (synthesis)
-> ``generate`` (codegen) -> ``build``/``load`` (runtime). :func:`design` is the
synthesis stage's controller design without the law (the SEOM's ε, the observer
gains), which :func:`analysis_json` and :func:`analysis_text` report beside the
process analysis (``smcgen analyze``). :func:`compile` runs the stages, and first
checks the output folder for a library built from the same model file and settings
(the *model hash*), so an unchanged model is loaded without any symbolic work.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from smcgen.errors import AnalysisError, CodegenError, ModelError, SynthesisError
from smcgen.version import __version__

__all__ = ["load_model", "analyze", "design", "analysis_json", "analysis_text", "synthesize",
           "generate", "compile", "export_fmu", "model_hash", "model_hash_of_file", "model_name",
           "regenerate"]

_VERSIONS = {"casadi": "3.8.2", "sympy": "1.14.0"}   # pinned in pyproject.toml


def load_model(path):
    """Model stage: read and validate a model file into a :class:`~smcgen.ir.ProcessModel`.

    Parameters
    ----------
    path : str or pathlib.Path
        A YAML model file (docs/model-format.md).

    Returns
    -------
    ProcessModel
        The process in deviation variables (f, g, Δf, Δg for a state-space process, or its
        transfer function or matrix), with the controller section and the scenarios.

    Raises
    ------
    ModelError
        The file cannot be read or is not a valid model; the message names the file, the
        line and column, and what to change.

    Examples
    --------
    >>> import smcgen
    >>> m = smcgen.load_model("models/ch3_cstr.yaml")
    >>> m.name, m.kind.name, m.time_unit
    ('ch3_cstr', 'STATE_SPACE', 'min')
    >>> m.state_space.states, m.input_limits, m.delay
    (('x1', 'x2'), (-10.0, 10.0), 0.5)
    >>> list(m.scenarios)[:3]
    ['nominal', 'without_predictor', 'disturbances']
    >>> smcgen.load_model("models/no_such_model.yaml")
    Traceback (most recent call last):
    ...
    smcgen.errors.ModelError: models/no_such_model.yaml: cannot read model file: ...
    """
    from smcgen.model import load_model as _load
    return _load(path)


def analyze(model):
    """Analysis stage: relative degree, matching, normal form, zeros, bounds of a model.

    Parameters
    ----------
    model : ProcessModel
        A loaded model (:func:`load_model`).

    Returns
    -------
    Analysis
        Relative degrees ρ, κ, w, the matching class, the linearization and zero
        polynomial, minimum phase, the normal form and zero dynamics, the Ψ_j and Q̃_j of
        a non-minimum-phase output, the bounds and the recommended scheme (docs/method.md,
        Analysis): facts of the process. ``smcgen analyze --json`` prints it with the
        controller's :func:`design` (docs/json-outputs.md).

    Raises
    ------
    AnalysisError
        The method cannot handle the model (e.g. an expression whose vanishing cannot be
        decided, an unobservable state); re-raised with the stage and the file as context.

    Examples
    --------
    >>> import smcgen
    >>> an = smcgen.analyze(smcgen.load_model("models/ch3_cstr.yaml"))
    >>> an.relative_degree, an.kappa, an.w, an.matching
    (1, 1, 1, 'generalized')
    >>> an.minimum_phase, an.recommended_scheme
    (True, 'adaptive_smc')
    >>> smcgen.analyze(smcgen.load_model("models/ex2_1_fopdt.yaml")).recommended_scheme
    'fopdt_smc'
    """
    from smcgen.analysis import analyze_model
    try:
        return analyze_model(model)
    except AnalysisError as exc:
        raise AnalysisError(f"stage analysis ({model.where('output')}): {exc}") from exc


def design(an, overrides=None):
    """Synthesis stage, the design only: what a controller section makes of the analysis.

    Parameters
    ----------
    an : Analysis
        The process analysis (:func:`analyze`).
    overrides : dict, optional
        Controller settings merged into the model's section (a scenario's ``controller:``).

    Returns
    -------
    ControllerDesign
        ``seom``: ε of the auxiliary output for the desired zeros (4.6)-(4.10), the
        ε-redesign (Fig. 4.2), λ_s, the singular and margin-lost times (a non-minimum-phase
        output or ``seom_smc``); ``observer``: the sliding-observer gains (4.56);
        ``notes``. The ``seom_smc`` law is built on the same design.

    Raises
    ------
    SynthesisError
        The design cannot be made (e.g. an unobservable state); with the stage and the
        file as context.

    Examples
    --------
    >>> import smcgen
    >>> from smcgen.pipeline import design
    >>> d = design(smcgen.analyze(smcgen.load_model("models/ch4_vdv_nonisothermal.yaml")))
    >>> [f"{e:.5g}" for e in d.seom.epsilon], round(d.seom.singular_time, 3)
    (['-0.00062415', '-0.0025991'], 2.31)
    >>> d.seom.redesign.passed, d.observer
    (True, None)
    """
    from smcgen.synthesis import design as _design
    try:
        return _design(an, overrides)
    except SynthesisError as exc:
        raise SynthesisError(f"stage synthesis ({_where(an.model, exc)}): {exc}",
                             exc.key) from exc


def analysis_json(an) -> dict:
    """The object ``smcgen analyze --json`` prints (docs/json-outputs.md): the analysis
    and the model's controller :func:`design` (its ``seom`` and ``observer`` keys)."""
    from smcgen.analysis.report import analysis_json as _json
    return _json(an, design(an))


def analysis_text(an) -> str:
    """The report ``smcgen analyze`` prints: the analysis and the controller :func:`design`."""
    from smcgen.analysis.report import analysis_text as _text
    return _text(an, design(an))


_FINGERPRINT: list = []


#: Parts of smcgen whose code determines the emitted C (the CLI, simulator and
#: reports do not): a change to any of them invalidates cached and generated code.
_CODE_PARTS = ("model", "analysis", "synthesis", "codegen", "ir.py", "symbolic.py", "settings.py",
               "runtime/build.py")


def code_fingerprint() -> str:
    """Hash of the smcgen sources and templates that determine the generated code."""
    if not _FINGERPRINT:
        root = Path(__file__).resolve().parent
        h = hashlib.sha256()
        for p in sorted(root.rglob("*")):
            rel = p.relative_to(root).as_posix()
            if (p.suffix in (".py", ".tmpl") and "__pycache__" not in p.parts
                    and any(rel == part or rel.startswith(part + "/") for part in _CODE_PARTS)):
                h.update(rel.encode() + b"\0" + p.read_bytes())
        _FINGERPRINT.append(h.hexdigest())
    return _FINGERPRINT[0]


def _hash(digest: str, overrides) -> str:
    from smcgen.runtime.build import CFLAGS
    h = hashlib.sha256()
    h.update(code_fingerprint().encode())
    h.update(digest.encode())
    h.update(json.dumps(overrides or {}, sort_keys=True, default=str).encode())
    h.update(json.dumps({"smcgen": __version__, **_VERSIONS, "cflags": CFLAGS},
                        sort_keys=True).encode())
    return h.hexdigest()[:32]


def model_hash(model, overrides=None) -> str:
    """Hash of the model file, the controller overrides, smcgen/CasADi/SymPy and the flags."""
    from smcgen.ir import thaw
    return _hash(model.digest, thaw(overrides) if overrides else None)


def model_hash_of_file(path, overrides=None) -> str:
    """The same hash from the file's bytes alone (no parsing: the cache-hit path)."""
    with open(path, "rb") as fh:
        return _hash(hashlib.sha256(fh.read()).hexdigest(), overrides)


def _where(model, exc) -> str:
    """``file:line`` of the key a synthesis error names (the controller section by
    default, or when the key has no line of its own)."""
    key = getattr(exc, "key", None)
    if key and model.lines.get(key):
        return model.where(key)
    return model.where("controller")


def synthesize(model_or_analysis, overrides=None):
    """Synthesis stage: the ControllerLaw of the model's scheme."""
    from smcgen.ir import Analysis
    from smcgen.synthesis import synthesize as _synth
    an = (model_or_analysis if isinstance(model_or_analysis, Analysis)
          else analyze(model_or_analysis))
    try:
        return _synth(an, overrides, model_hash(an.model, overrides))
    except SynthesisError as exc:
        raise SynthesisError(f"stage synthesis ({_where(an.model, exc)}): {exc}",
                             exc.key) from exc


def generate(law):
    """Codegen stage: C sources, header and manifest, in memory."""
    from smcgen.codegen import generate as _gen
    try:
        return _gen(law)
    except CodegenError as exc:
        raise CodegenError(f"stage codegen ({law.name}): {exc}") from exc


def compile(model, out_dir, overrides=None, compiler=None):
    """Model -> loaded :class:`~smcgen.runtime.CompiledController` in ``out_dir``.

    Runs every stage: analysis, synthesis of the model's controller section, C code
    generation, the build with the system C compiler (docs/c-contract.md, Build) and
    the checked load. An unchanged model (same model hash) reuses the library already
    in ``out_dir`` without any symbolic work.

    Parameters
    ----------
    model : ProcessModel or str or pathlib.Path
        A loaded model or the path of a model file; it needs a ``controller:`` section.
    out_dir : str or pathlib.Path
        The build folder (a cache keyed by the model hash); it receives ``NAME.c``,
        ``NAME.h``, ``NAME.manifest.json`` and the library ``libNAME``.
    overrides : dict, optional
        Controller settings merged into the model's section (as a scenario's
        ``controller:``, docs/model-format.md §4).
    compiler : str, optional
        The C compiler to run (default: the first of ``cc``, ``gcc``, ``clang`` found).

    Returns
    -------
    CompiledController
        The loaded controller: ``step(y) -> u`` in absolute units.

    Raises
    ------
    ModelError
        The file is invalid, or the controller section is missing or wrong.
    AnalysisError, SynthesisError, CodegenError
        A stage cannot handle the model or its settings (the message names the stage).
    BuildError
        The C compiler failed or is missing.

    Examples
    --------
    >>> import tempfile, smcgen
    >>> out = tempfile.mkdtemp()
    >>> ctrl = smcgen.compile("models/ch3_cstr.yaml", out)
    >>> ctrl.name, ctrl.ny, ctrl.nu, list(ctrl.manifest["measured"])
    ('ch3_cstr', 2, 1, ['x1', 'x2'])
    >>> round(ctrl.step([0.544, 1.686]), 4)        # x(0) = x_op + (0.4, 0.8)
    -6.0058
    >>> import os
    >>> sorted(f for f in os.listdir(out) if not f.startswith("."))
    ['ch3_cstr.c', 'ch3_cstr.h', 'ch3_cstr.manifest.json', 'ch3_cstr_casadi.inc', 'libch3_cstr...']
    """
    from smcgen.runtime import build, build_lock, cached_build, load
    out = Path(out_dir)
    if isinstance(model, (str, Path)):
        path = Path(model)
        name = model_name(path)
        if name is not None and out.is_dir():
            with build_lock(out, name):
                hit = cached_build(out, name, model_hash_of_file(path, overrides))
                if hit is not None:
                    return load(hit)
        model = load_model(path)
    key = model_hash(model, overrides)
    if out.is_dir():
        with build_lock(out, model.name):
            hit = cached_build(out, model.name, key)
            if hit is not None:
                return load(hit)
    # The symbolic stages run before anything is written: a model they refuse leaves no
    # output folder behind (not even an empty one or a lock file).
    gen = generate(synthesize(model, overrides))
    # one build of a model name into one folder at a time (two processes compiling files
    # with the same name would otherwise load each other's library)
    with build_lock(out, model.name):
        hit = cached_build(out, model.name, key)      # built meanwhile by another process
        if hit is not None:
            return load(hit)
        return load(build(gen, out, compiler))


def export_fmu(model, out_dir, overrides=None, compiler=None) -> Path:
    """Model -> ``out_dir/NAME.fmu``, an FMI 2.0 co-simulation FMU of its controller.

    Synthesizes and emits the controller as :func:`compile` does, adds the FMI wrapper and
    model description (:mod:`smcgen.codegen.fmi`) and compiles and zips them
    (:mod:`smcgen.runtime.fmu`); docs/fmu.md describes the interface.

    Parameters
    ----------
    model : ProcessModel or str or pathlib.Path
        A loaded model or the path of a model file with a ``controller:`` section.
    out_dir : str or pathlib.Path
        The folder that receives ``NAME.fmu``.
    overrides : dict, optional
        Controller settings merged into the model's section.
    compiler : str, optional
        The C compiler to run.

    Returns
    -------
    pathlib.Path
        The FMU file.

    Examples
    --------
    >>> import tempfile, zipfile, smcgen
    >>> fmu = smcgen.export_fmu("models/ch3_cstr.yaml", tempfile.mkdtemp())
    >>> fmu.name, sorted(zipfile.ZipFile(fmu).namelist())[:2]
    ('ch3_cstr.fmu', ['binaries/linux64/ch3_cstr.so', 'modelDescription.xml'])
    """
    from smcgen.codegen.fmi import FmuInterface, duplicate_name, emit_fmu_files, variable_names
    from smcgen.runtime.fmu import build_fmu
    if isinstance(model, (str, Path)):
        model = load_model(model)
    gen = generate(synthesize(model, overrides))
    units = dict(model.units)
    ss = model.state_space
    if ss is not None:
        output = next((n for n, xs in zip(ss.states, ss.x) if ss.h == xs), "y")
        output_op = float(ss.output_op)
        output_unit = units.get(output)
    else:
        output, output_op, output_unit = "y", 0.0, units.get("y")
    iface = FmuInterface(units=units, output=output, output_op=output_op,
                         output_unit=output_unit, description=model.title)
    clash = duplicate_name(variable_names(gen, iface))
    if clash is not None:
        raise ModelError(f"the FMU would have two variables named '{clash}': a state or the "
                         "input has the name of one of the FMU's own variables (status, "
                         "setpoint, setpoint_i, or the input's INPUTj for a transfer matrix); "
                         "rename it", None, model.where("states"))
    return build_fmu(gen, emit_fmu_files(gen, iface), out_dir, compiler)


def regenerate(models_dir="models", generated_dir="generated", check=False) -> list:
    """Emit the C of every model in ``models_dir`` whose scheme is implemented.

    Writes ``generated_dir/NAME/`` (sources, header, manifest; no binary). With
    ``check``, writes nothing and reports which folders differ from what would be
    emitted. Returns ``[(name, status)]`` with status ``ok``, ``written``, ``stale``
    or ``skipped: reason``.
    """
    from smcgen.runtime.build import write_sources
    from smcgen.schemes import scheme_names
    out = []
    for path in sorted(Path(models_dir).glob("*.yaml")):
        model = load_model(path)
        scheme = (model.controller or {}).get("scheme")
        if scheme not in scheme_names():
            why = f"scheme {scheme} not implemented yet" if scheme else "no controller section"
            out.append((model.name, f"skipped: {why}"))
            continue
        gen = generate(synthesize(model))
        target = Path(generated_dir) / model.name
        same = target.is_dir() and sorted(p.name for p in target.iterdir()) == sorted(gen.files) \
            and all((target / f).read_bytes() == data for f, data in gen.files.items())
        if same:
            out.append((model.name, "ok"))
        elif check:
            out.append((model.name, "stale"))
        else:
            if target.is_dir():
                for p in target.iterdir():
                    if p.name not in gen.files and p.is_file():
                        p.unlink()
            write_sources(gen, target)
            out.append((model.name, "written"))
    return out


def model_name(path: Path) -> str | None:
    """The model's ``name:`` by a cheap textual scan (only to locate its cache entry)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.startswith("name:"):
                    value = line.split(":", 1)[1].split("#", 1)[0].strip()
                    return value if value.replace("_", "").isalnum() else None
    except OSError:
        return None
    return None

