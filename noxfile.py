"""Sessions: tests, nest, lint, smoke, reproduce, studies, site, bench, brian2.

Every session installs the package from ``environment/constraints.txt`` (exact pins;
``torch==2.13.0`` CPU). ``nox -s tests nest smoke`` is the test command (what ``.ci/run``
calls); ``nox -s reproduce`` regenerates the paper's figures and results (``notebooks/NN_*``),
``nox -s studies`` those of the studies (``notebooks/studies/``), ``nox -s site`` renders the
executed notebooks of their last runs to static HTML in ``site/``.
"""

from __future__ import annotations

import os

import nox

PYTHON = "3.11"
CONSTRAINTS = "environment/constraints.txt"
KERNEL = "tigrillo"

nox.options.sessions = ["lint", "tests", "nest", "smoke"]
nox.options.reuse_existing_virtualenvs = True
nox.options.error_on_missing_interpreters = True

# Benchmarks and tests pin their own torch thread counts; keep OpenMP to the 2 cores. Do not set
# MKL_NUM_THREADS: with it, NEST 3.10 segfaults in ResetKernel once torch is loaded (seen here).
#
# The same numbers on every x86-64 machine: numpy (its ufuncs and OpenBLAS), torch's MKL and
# torch's own kernels each pick code for the CPU they find (AVX2, AVX-512, ...), and those
# differ in the last bits (measured here: np.log, np.exp, np.arctan2, a pycma search and a
# float64 RLS step differ between the paths). CMA-ES gait searches and closed-loop runs are
# chaotic, so that grows into other gaits and other metrics. Pinned as below, this AVX-512
# machine gives the results committed from an earlier machine: the gait searches to the last
# bit (OpenBLAS on Haswell kernels; on its AVX-512 ones the walking search of seed 1 finds
# another gait), and the learning runs once MKL takes its AVX path (on its AVX2 path the
# open-loop error differs in the 13th digit). Every x86-64 CPU of the last decade has these.
# (Our reservoir kernel gives the same bits on every instruction set by construction; MuJoCo
# does not dispatch on the CPU.)
_NUMPY_AVX512 = ("AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL "
                 "AVX512_ICL AVX512_SPR")
SAME_NUMBERS_ENV = {"OPENBLAS_CORETYPE": "Haswell", "MKL_CBWR": "AVX",
                    "ATEN_CPU_CAPABILITY": "avx2", "NPY_DISABLE_CPU_FEATURES": _NUMPY_AVX512}
THREAD_ENV = {"OMP_NUM_THREADS": "2", "MUJOCO_GL": "egl", "PYTHONHASHSEED": "0",
              "MPLBACKEND": "Agg", **SAME_NUMBERS_ENV}


def install(session: nox.Session, *extras: str) -> None:
    """The package (editable, so paths resolve to this checkout) with ``extras``, pinned."""
    spec = f".[{','.join(extras)}]" if extras else "."
    session.install("-c", CONSTRAINTS, "-e", spec)


def build_kernel(session: nox.Session) -> None:
    """The reservoir's C++ kernel, built once before anything uses it (a notebook, a test, a
    Dask worker), so no run waits on another's build; ``python -m tigrillo_lib.snn.build``."""
    session.run("python", "-m", "tigrillo_lib.snn.build", env=THREAD_ENV)


def register_kernel(session: nox.Session) -> None:
    """The Jupyter kernel papermill runs the notebooks in: this session's interpreter."""
    session.run("python", "-m", "ipykernel", "install", "--sys-prefix", "--name", KERNEL,
                "--display-name", "Python (tigrillo)", silent=True)


@nox.session(python=PYTHON)
def tests(session: nox.Session) -> None:
    """Unit and integration tests (not the NEST or Brian2 comparisons); with the notebook
    tools, for the test that runs a notebook in a kernel."""
    install(session, "test", "notebooks", "nir")
    build_kernel(session)
    session.run("pytest", "-m", "not nest and not brian2", *session.posargs, env=THREAD_ENV)


@nox.session(python=PYTHON)
def nest(session: nox.Session) -> None:
    """The torch neuron and reservoir against NEST 3.10 (nest-simulator from PyPI), and the
    PyNN 0.13 export of a controller on it."""
    install(session, "test", "nest", "pynn")
    build_kernel(session)
    session.run("pytest", "-m", "nest", *session.posargs, env=THREAD_ENV)


@nox.session(python=PYTHON)
def lint(session: nox.Session) -> None:
    """ruff over the package, tests, notebooks and this file."""
    session.install("-c", CONSTRAINTS, "ruff")
    session.run("ruff", "check", "tigrillo_lib", "tests", "notebooks", "noxfile.py")


@nox.session(python=PYTHON)
def smoke(session: nox.Session) -> None:
    """Every notebook, the paper's and the studies, at small size (``smoke=True``) into a
    scratch folder; fails on any cell. Then their executed copies rendered to the scratch
    site (``smoke-out/site/index.html``), and 5 of the smoke run's cache entries recomputed
    from empty caches (``--verify 5``). ``nox -s smoke -- 03 studies/01`` runs a subset."""
    install(session, "notebooks", "pynn")
    build_kernel(session)
    register_kernel(session)
    out = os.path.join(session.create_tmp(), "smoke-out")
    session.run("python", "-m", "tigrillo_lib.infra.reproduce", "--set", "all", "--smoke",
                "--out", out, "--kernel", KERNEL, *session.posargs, env=THREAD_ENV)
    session.run("python", "-m", "tigrillo_lib.infra.site", "--src",
                os.path.join(out, "notebooks"), "--out", os.path.join(out, "site"),
                env=THREAD_ENV)
    if not session.posargs:  # the whole smoke run: its caches hold every notebook's entries
        session.run("python", "-m", "tigrillo_lib.infra.reproduce", "--smoke", "--out", out,
                    "--verify", "5", "--verify-seed", "0", env=THREAD_ENV)


def run_notebooks(session: nox.Session, which: str) -> None:
    """``python -m tigrillo_lib.infra.reproduce --set which`` with the session's arguments
    (with PyNN and NEST: notebook 05 replays controllers with NEST as the brain)."""
    install(session, "notebooks", "pynn")
    build_kernel(session)
    register_kernel(session)
    session.run("python", "-m", "tigrillo_lib.infra.reproduce", "--set", which, "--kernel",
                KERNEL, *session.posargs, env=THREAD_ENV)


@nox.session(python=PYTHON)
def reproduce(session: nox.Session) -> None:
    """The paper's notebooks (``notebooks/NN_*.py``): writes figures/ and data/results/ (and
    SUMMARY.md); a notebook unchanged since its last run is skipped.

    ``nox -s reproduce -- 02 05`` runs a subset; ``-- --force`` recomputes; ``-- --full``
    passes ``full=True`` to the notebooks that declare it (their larger sets); ``-- --list``
    says what would run and how long each took; ``-- --verify 5`` recomputes 5 cached
    entries and fails on a difference.
    """
    run_notebooks(session, "paper")


@nox.session(python=PYTHON)
def studies(session: nox.Session) -> None:
    """The studies beyond the paper (``notebooks/studies/*.py``), as ``reproduce`` runs the
    paper's notebooks (the same arguments: names, ``--force``, ``--full``, ``--list``)."""
    run_notebooks(session, "studies")


@nox.session(python=PYTHON)
def site(session: nox.Session) -> None:
    """The executed notebooks of the last ``reproduce`` and ``studies`` runs
    (``data/results/notebooks/``) as static HTML in ``site/`` (``site/index.html``);
    ``nox -s site -- --src DIR --out DIR`` renders others."""
    install(session, "notebooks")
    session.run("python", "-m", "tigrillo_lib.infra.site", *session.posargs, env=THREAD_ENV)


@nox.session(python=PYTHON)
def bench(session: nox.Session) -> None:
    """Speed benchmarks, printed: ``nox -s bench -- body snn`` (no name: all)."""
    install(session, "nest", "pynn")
    build_kernel(session)
    env = dict(THREAD_ENV)
    brian2_python = os.path.join(session.virtualenv.location, "..", "brian2", "bin", "python")
    if os.path.exists(brian2_python):
        env["TIGRILLO_BRIAN2_PYTHON"] = os.path.abspath(brian2_python)
    session.run("python", "-m", "tigrillo_lib.bench", *session.posargs, env=env)


@nox.session(python=PYTHON)
def brian2(session: nox.Session) -> None:
    """Brian2 2.9.0 (needs numpy<2.4) in its own environment, for the reservoir benchmark.

    Run it once before ``nox -s bench`` to include Brian2 in the side-by-side figures.
    """
    install(session, "test")
    session.install("-c", CONSTRAINTS, "brian2==2.9.0")
    session.run("python", "-c", "import brian2; print('brian2', brian2.__version__)")
