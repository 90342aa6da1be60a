"""The wheel: what it carries, and the app installed from it into a new venv, served by mixing-kb over real HTTP."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import sysconfig
import time
import urllib.error
import urllib.request
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest
import rdflib

import mixing_kb
from mixing_kb.core.compiled import COMPILED, compiler_at_hand

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "mixing_kb"
NPM = ROOT / "node_modules" / "vis-network"
VIS = "standalone/umd/vis-network.min.js"
YASGUI = "build/yasgui.min.js"
# the files of each npm package that setup.py copies into the wheel
VENDOR = [VIS, "LICENSE-MIT", "LICENSE-APACHE-2.0", "package.json"]
PACKAGES = {"vis-network": VENDOR, "@zazuko/yasgui": [YASGUI, "build/yasgui.min.css", "package.json"]}
VENDORED = {f"mixing_kb/web/vendor/{package}/{name}": ROOT / "node_modules" / package / name
            for package, names in PACKAGES.items() for name in names}
STIR = {"task": "stir", "ingredients": ["milk"], "tool": "wooden spoon", "container": "pot"}
SKOS = rdflib.Namespace("http://www.w3.org/2004/02/skos/core#")


def source_files() -> set[str]:
    """Every file of the package in the source tree, as a wheel names it (no caches, no copied npm files)."""
    files = set()
    for path in PACKAGE.rglob("*"):
        relative = path.relative_to(ROOT)
        copied = relative.parts[:3] == ("mixing_kb", "web", "vendor")
        built = path.suffix == ".so"  # what the editable install compiled in place (compiled_names)
        if path.is_file() and "__pycache__" not in relative.parts and not copied and not built:
            files.add(relative.as_posix())
    return files


def clean_env(**extra: str) -> dict[str, str]:
    """This environment without what would point Python or the app at the source tree or its config."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "VIRTUAL_ENV", "FLASK_APP")
           and not k.startswith("MIXING_")}
    return {**env, "PYTHONNOUSERSITE": "1", **extra}


def run(*args, cwd: Path, env: dict[str, str] | None = None, timeout: float = 300) -> str:
    done = subprocess.run([str(a) for a in args], cwd=cwd, env=env or clean_env(), capture_output=True, text=True,
                          timeout=timeout)
    assert done.returncode == 0, f"{args} exited {done.returncode}\n{done.stdout}\n{done.stderr}"
    return done.stdout


@pytest.fixture(scope="session")
def source(tmp_path_factory) -> Path:
    """A copy of what the build reads, so no build/ folder of an earlier build can leak into the wheel."""
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(PACKAGE, src / "mixing_kb", ignore=shutil.ignore_patterns("__pycache__", "vendor", "*.so"))
    (src / "node_modules").symlink_to(ROOT / "node_modules", target_is_directory=True)
    return src


def build_wheel(source: Path, out: Path) -> Path:
    """pip's wheel of a source folder or sdist, without network and with this interpreter's setuptools."""
    run(sys.executable, "-m", "pip", "wheel", source, "--no-deps", "--no-build-isolation", "--no-index", "-w", out,
        cwd=out)
    (built,) = out.glob("mixing_kb-*.whl")
    return built


@pytest.fixture(scope="session")
def wheel(source, tmp_path_factory) -> Path:
    return build_wheel(source, tmp_path_factory.mktemp("dist"))


@pytest.fixture(scope="session")
def wheel_names(wheel) -> set[str]:
    with zipfile.ZipFile(wheel) as zf:
        return set(zf.namelist())


@dataclass
class Venv:
    root: Path
    empty: Path  # a folder with nothing in it, to run from

    def bin(self, name: str) -> Path:
        return self.root / "bin" / name


@pytest.fixture(scope="session")
def venv(wheel, tmp_path_factory) -> Venv:
    """A new venv with the wheel installed, offline; the other dependencies come from this interpreter's site."""
    root = tmp_path_factory.mktemp("venv") / "venv"
    empty = tmp_path_factory.mktemp("empty")
    run(sys.executable, "-m", "venv", "--system-site-packages", root, cwd=empty)
    # --force-reinstall: the same version is installed, editable, in the inherited site-packages; a pip that took it
    # as the requirement met would leave the venv without the wheel (test_the_venv_imports_... would catch that)
    run(root / "bin" / "python", "-m", "pip", "install", "--no-deps", "--no-index", "--force-reinstall",
        "--disable-pip-version-check", wheel, cwd=empty)
    return Venv(root, empty)


# ---- the wheel's contents

def compiled_names(names) -> set[str]:
    """The extension modules among a wheel's names: what setup.py compiled with mypyc."""
    return {n for n in names if n.endswith(".so")}


def test_the_wheel_carries_every_file_of_the_package_and_nothing_else(wheel_names):
    inside = {n for n in wheel_names if n.startswith("mixing_kb/") and not n.startswith("mixing_kb/web/vendor/")
              and n not in compiled_names(wheel_names)}
    expected = source_files()
    assert {"mixing_kb/ontology/mixing.owl", "mixing_kb/web/templates/index.html"} <= expected
    assert expected - inside == set(), "missing from the wheel"
    assert inside - expected == set(), "in the wheel but not in the source tree"


def test_the_wheel_carries_the_compiled_modules_and_their_sources_where_a_compiler_is(wheel_names):
    if not compiler_at_hand():
        pytest.skip("no C compiler or no Python.h: setup.py leaves the modules plain Python")
    tag = sysconfig.get_config_var("EXT_SUFFIX")
    expected = {name.replace(".", "/") + tag for name in COMPILED} | {"mixing_kb__mypyc" + tag}
    assert compiled_names(wheel_names) == expected
    assert {name.replace(".", "/") + ".py" for name in COMPILED} <= wheel_names  # the source, for the freshness check


def test_the_wheel_carries_every_static_file(wheel_names):
    static = {p.relative_to(ROOT).as_posix() for p in (PACKAGE / "web" / "static").rglob("*") if p.is_file()}
    assert any(name.endswith(".css") for name in static) and any(name.endswith(".js") for name in static)
    assert static <= wheel_names


def test_the_wheel_carries_vis_network_yasgui_and_their_licences_as_npm_installed_them(wheel):
    with zipfile.ZipFile(wheel) as zf:
        for name, source in VENDORED.items():
            assert zf.read(name) == source.read_bytes()
        vendored = {n for n in zf.namelist() if n.startswith("mixing_kb/web/vendor/")}
    assert vendored == set(VENDORED)


def test_a_wheel_built_from_the_sdist_carries_vis_network_and_yasgui_too(source, tmp_path):
    (tmp_path / "sdist").mkdir()
    (tmp_path / "wheel").mkdir()
    name = run(sys.executable, "-c", "import sys; from setuptools import build_meta; "
               "print(build_meta.build_sdist(sys.argv[1]))", tmp_path / "sdist", cwd=source).split()[-1]
    # pip unpacks the sdist elsewhere: the npm files can only come from the sdist itself
    with zipfile.ZipFile(build_wheel(tmp_path / "sdist" / name, tmp_path / "wheel")) as zf:
        vendored = {n: zf.read(n) for n in zf.namelist() if n.startswith("mixing_kb/web/vendor/")}
    assert vendored == {name: source.read_bytes() for name, source in VENDORED.items()}


def test_the_wheel_declares_the_console_script(wheel):
    with zipfile.ZipFile(wheel) as zf:
        (entry_points,) = [n for n in zf.namelist() if n.endswith(".dist-info/entry_points.txt")]
        text = zf.read(entry_points).decode()
    assert re.search(r"^\[console_scripts\]\s*^mixing-kb = mixing_kb\.web\.console:main$", text, re.M), text


# ---- installed in a venv

def test_the_venv_runs_the_compiled_graph_builder_from_the_wheel(venv):
    if not compiler_at_hand():
        pytest.skip("no C compiler or no Python.h: setup.py leaves the modules plain Python")
    code = "import importlib, sys; [print(importlib.import_module(name).__file__) for name in sys.argv[1:]]"
    out = run(venv.bin("python"), "-c", code, *COMPILED, cwd=venv.empty)
    assert [Path(line).name for line in out.splitlines()] == [
        name.rsplit(".", 1)[1] + sysconfig.get_config_var("EXT_SUFFIX") for name in COMPILED]


def test_the_venv_imports_mixing_kb_from_its_own_site_packages(venv):
    out = run(venv.bin("python"), "-c",
              "import mixing_kb, sysconfig; print(mixing_kb.__file__); print(sysconfig.get_paths()['purelib'])",
              cwd=venv.empty)
    imported, purelib = map(Path, out.splitlines())
    assert imported.is_relative_to(purelib)
    assert not imported.is_relative_to(ROOT)
    assert imported.parent != Path(mixing_kb.__file__).parent  # not the editable install either


def documented_stir_milk() -> tuple[str, str, str]:
    """From the ontology's sources, not the engine: milk's ingredient type, its stirring rule and that rule's motion."""
    graph = rdflib.Graph().parse(ROOT / "ontology" / "src" / "mixing.ttl")
    (milk,) = graph.subjects(SKOS.altLabel, rdflib.Literal("milk", lang="en"))
    (kind,) = (str(parent).rsplit("#", 1)[-1] for parent in graph.objects(milk, rdflib.RDFS.subClassOf))
    for line in (ROOT / "ontology" / "src" / "rules.swrl").read_text().splitlines():
        if line.startswith(("#", "@")) or "->" not in line:
            continue
        name, rule = line.split(":", 1)
        body, head = rule.split("->")
        classes = set(re.findall(r"(\w+)\(\?\w+\)", body))
        if "StirringTask" in classes and {c for c in classes if c.endswith("Ingredient")} == {kind}:
            return kind, name.strip(), re.match(r"\s*(\w+)\(", head).group(1)
    raise AssertionError(f"rules.swrl has no stirring rule for {kind} alone")


def test_the_installed_flask_cli_infers(venv, tmp_path):
    kind, rule, motion = documented_stir_milk()
    # python -m flask: with the inherited site-packages the venv has no flask script of its own
    out = run(venv.bin("python"), "-m", "flask", "--app", "mixing_kb.web", "infer", "--task", "stir",
              "--ingredient", "milk", "--tool", "wooden spoon", "--container", "pot", "--json",
              cwd=venv.empty, env=clean_env(MIXING_INSTANCE_PATH=str(tmp_path / "instance")))
    result = json.loads(out)
    assert (result["signature"], result["rule"]["name"]) == ([kind], rule)
    assert [m["name"] for m in result["motions"]] == [motion]


# ---- mixing-kb serve from the venv, over HTTP

@dataclass
class Server:
    url: str
    process: subprocess.Popen
    log: Path

    def request(self, path: str, body: dict | None = None) -> tuple[int, dict[str, str], bytes]:
        data = json.dumps(body).encode() if body is not None else None
        req = urllib.request.Request(self.url + path, data=data,
                                     headers={"Content-Type": "application/json"} if data else {})
        opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))  # loopback, never a proxy
        try:
            with opener.open(req, timeout=60) as response:
                return response.status, dict(response.headers), response.read()
        except urllib.error.HTTPError as exc:
            return exc.code, dict(exc.headers), exc.read()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(venv, tmp_path_factory):
    """mixing-kb serve (gunicorn) from the venv, run in an empty folder, on a free loopback port."""
    instance = tmp_path_factory.mktemp("served") / "instance"
    log = instance.parent / "server.log"
    port = free_port()
    with log.open("wb") as out:
        process = subprocess.Popen([str(venv.bin("mixing-kb")), "serve", "--host", "127.0.0.1", "--port", str(port)],
                                   cwd=venv.empty, env=clean_env(MIXING_INSTANCE_PATH=str(instance)),
                                   stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 120  # a hang guard: the loop ends as soon as the port answers
        while True:
            try:
                process.wait(timeout=0.05)
            except subprocess.TimeoutExpired:
                pass
            else:
                pytest.fail(f"mixing-kb serve exited {process.returncode}:\n{log.read_text()}", pytrace=False)
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    pytest.fail(f"mixing-kb serve did not listen on {port}:\n{log.read_text()}", pytrace=False)
        yield Server(f"http://127.0.0.1:{port}", process, log)
    finally:
        process.terminate()
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=30)
        try:
            os.killpg(process.pid, signal.SIGKILL)  # whatever of its own process group outlived it
        except ProcessLookupError:
            pass


def test_the_served_page_loads_vis_network_from_the_wheel(server):
    status, _, page = server.request("/")
    assert status == 200
    text = page.decode()
    assert '<div id="graph"' in text
    assert '<script defer src="/vendor/vis-network/standalone/umd/vis-network.min.js"></script>' in text
    assert "npm ci" not in text  # the notice shown when the front-end build is missing


def test_the_served_vendor_file_is_vis_network(server):
    status, headers, body = server.request(f"/vendor/vis-network/{VIS}")
    assert status == 200
    assert "javascript" in headers["Content-Type"]
    assert body == (NPM / VIS).read_bytes()


def test_the_served_yasgui_is_the_wheels(server):
    status, headers, body = server.request(f"/vendor/yasgui/{YASGUI}")
    assert status == 200
    assert "javascript" in headers["Content-Type"]
    assert body == (ROOT / "node_modules" / "@zazuko" / "yasgui" / YASGUI).read_bytes()


def test_every_static_file_is_served(server):
    for path in sorted((PACKAGE / "web" / "static").rglob("*")):
        if path.is_file():
            status, _, body = server.request("/static/" + path.relative_to(PACKAGE / "web" / "static").as_posix())
            assert (status, body) == (200, path.read_bytes()), path


def test_the_served_api_infers_the_documented_motion(server):
    kind, rule, motion = documented_stir_milk()
    assert (kind, motion) == ("LiquidIngredient", "CircularMotion")  # the ontology's sources say so, as README does
    status, _, body = server.request("/api/infer", STIR)
    assert status == 200, body
    result = json.loads(body)
    assert result["signature"] == [kind]
    assert result["rule"]["name"] == rule
    assert [m["name"] for m in result["motions"]] == [motion]
    assert result["motions"][0]["feasible"] is True


def test_the_served_api_refuses_bad_input_with_json(server):
    status, headers, body = server.request("/api/infer", {"task": "stir"})
    assert status == 400
    assert headers["Content-Type"].startswith("application/json")
    assert json.loads(body)["error"]["field"] == "ingredients"


def test_a_simulation_runs_to_done_on_the_served_app(server):
    kind, rule, motion = documented_stir_milk()
    status, headers, body = server.request("/api/simulations", {**STIR, "settings": {"repetitions": 1}})
    assert status == 202, body
    status_url = json.loads(body)["status_url"]
    assert headers["Location"] == status_url
    deadline = time.monotonic() + 180  # a hang guard; each answer is awaited, the poll goes on until the job ends
    while True:
        status, _, body = server.request(status_url)
        assert status == 200, body
        job = json.loads(body)
        if job["status"] in ("done", "failed"):
            break
        assert time.monotonic() < deadline, f"still {job['status']} after 180 s\n{server.log.read_text()}"
        try:
            server.process.wait(timeout=0.1)
            pytest.fail(f"the server exited {server.process.returncode}\n{server.log.read_text()}")
        except subprocess.TimeoutExpired:
            pass
    assert job["status"] == "done", job["error"]
    assert job["result"]["motions"] == [motion]
    status, headers, png = server.request(f"{status_url}/snapshot.png")
    assert status == 200 and png.startswith(b"\x89PNG\r\n\x1a\n")


def test_the_page_served_from_the_wheel_draws_the_graph(browser, server):
    problems: list[str] = []
    context = browser.new_context(base_url=server.url)
    try:
        tab = context.new_page()
        tab.on("pageerror", lambda exc: problems.append(f"page error: {exc}"))
        tab.on("console", lambda m: problems.append(f"console error: {m.text}") if m.type == "error" else None)
        tab.goto("/")
        tab.wait_for_selector("[data-testid=graph][data-state=ready]", state="attached", timeout=60_000)
        assert tab.evaluate("window.graphView.data.nodes.length") > 0
        tab.evaluate("0")  # a round trip delivers the console events still on their way
    finally:
        context.close()
    assert problems == []
