"""`python -m studio serve`: Fatigue Studio in the browser (viser).

``StudioApp`` is the wiring: one ``StudioState`` (``state.py``; every browser tab shares
the session) behind one lock, the store, the job processes, the worker threads, the
viser server and the MuJoCo scene of the session's design (``scene_for`` its task; the
first is built in a thread, so HTTP answers at once; another design draws its own canvas,
``show_design``; the selected person's arm is drawn from their own scene, built in the
body worker, ``show_body``). Each tab
of the page is a module of ``studio.app.tabs`` over these (``tabs/__init__.py`` says how
to add one). ``serve()`` runs a StudioApp until it is asked to stop.

Only the standard library is imported at the top of this module: ``serve()`` installs
its signal handlers before viser, plotly or the scene are imported.
"""

from __future__ import annotations

import ipaddress
import sys
import threading
import time
import traceback
import webbrowser
from pathlib import Path

from studio.app.stopping import StopSignal
from studio.errors import StudioError

THREAD_JOIN_S = 5.0           # player and job poller: they stop within one tick
SCENE_JOIN_S = 60.0           # the scene thread stops between its build steps
#: The folded control panel's title in the user's view (``set_view``): how to get it back.
EYES_LABEL = "User's eyes: click this bar to unfold the controls"


class StudioApp:
    """The studio server: viser GUI + scene over the headless core."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080,
                 sessions_dir: str | None = None, verbose: bool = False,
                 design=None, design_source: str | None = None):
        """``design``: the ``studio.design.design.Design`` to open (default: the method's
        three-button design); ``design_source``: the file it came from (named in messages)."""
        import viser

        from studio.app import browser_fixes
        from studio.app.designform import Draft
        from studio.app.editing import default_layout
        from studio.app.events import Events
        from studio.app.jobs import JobManager, store_path
        from studio.app.scenes import Scenes
        from studio.app.service import BlockCache, Worker, quiet_stdout
        from studio.app.state import StudioState
        from studio.app.tabs import Tabs
        from studio.app.tabs.placement_folder import placed
        from studio.app.view import DEFAULT_VIEW, VIEWS, setup_lighting
        from studio.store import Store

        self.sessions_dir = Path(sessions_dir) if sessions_dir is not None else None
        self.store = Store(store_path(sessions_dir))
        self.interrupted_at_start = self.store.mark_interrupted()
        self.job_manager = JobManager(self.store)
        self.scenes = Scenes()
        self.blocks = BlockCache()        # simulated blocks of earlier layouts (drags)
        self.state = StudioState()
        if design is not None:
            design, self.state.ranged = placed(design, None)   # a ranged design: placed
            self.state.design = design
            self.state.draft = Draft.of(self.state.ranged or design)
            self.state.design_source = design_source or design.name
            self.state.layout = default_layout(design)
        self.lock = threading.RLock()
        self.scene_ready = threading.Event()
        self.stopping = threading.Event()
        self.scene = None
        self.drawing = None
        self.view = None
        self.load_error = ""
        with quiet_stdout():       # viser's banner; serve() prints the URL itself
            self.server = viser.ViserServer(host=host, port=port, label="Fatigue Studio",
                                            verbose=verbose)
        self.host = host
        self.port = self.server.get_port()
        setup_lighting(self.server)
        browser_fixes.install(self.server)
        self.eval_worker = Worker("studio-evaluate")
        self.side_worker = Worker("studio-replay")    # replays of other users (RL)
        self.costmap_worker = Worker("studio-costmap")
        self.placement_worker = Worker("studio-placement")   # the placement map overlay
        self.design_worker = Worker("studio-design")   # a design's check and job methods
        self.body_worker = Worker("studio-body")       # the selected person's scene and arm
        gui = self.server.gui
        gui.configure_theme(control_width="large", dark_mode=False, show_logo=False,
                            brand_color=(52, 120, 220))
        self.server.initial_camera.position, self.server.initial_camera.look_at = VIEWS[DEFAULT_VIEW]
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        self.gui_status = gui.add_markdown("Scene: building the arm (a few seconds)...")
        self.events = Events()          # what one tab tells the others (studio.app.events)
        self.tabs = Tabs(self)
        self.server.on_client_connect(lambda client: self.set_view(client, DEFAULT_VIEW))
        self._scene_thread = threading.Thread(target=self._load_scene, name="studio-scene",
                                              daemon=True)
        self._threads = [
            threading.Thread(target=self.tabs.replay.player_loop, name="studio-player", daemon=True),
            threading.Thread(target=self.tabs.jobs.poll_loop, name="studio-jobs", daemon=True)]
        for t in [self._scene_thread, *self._threads]:
            t.start()

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}"

    def set_view(self, client, name: str) -> None:
        """Put one browser tab's camera at a preset view (``view.VIEWS``: the user's eyes,
        over the shoulder, side, front) of the design's canvas."""
        from studio.app.view import DEFAULT_FOV, EYES, eyes_view, view_of
        with self.lock:
            scene = self.scene
            eye_scene = self.drawing.scene if self.drawing is not None else None
        pos, look = view_of(name, scene, eye_scene, client.camera)
        fov = DEFAULT_FOV
        if name == EYES and scene is not None:
            pos, look, fov = eyes_view(scene, eye_scene, client.camera)
        if name == EYES:
            # viser's control panel floats over the 3D view's right-hand columns: folded to
            # its title bar, which says how to unfold it, it leaves the whole canvas seen,
            # framed below that bar (``view.PANEL_BAR_PX``).
            client.gui.set_panel_label(EYES_LABEL)
            client.gui.main_panel.minimize()
        else:
            client.gui.set_panel_label(None)
        with client.atomic():
            client.camera.fov = float(fov)
            client.camera.up_direction = (0.0, 0.0, 1.0)
            client.camera.position = pos
            client.camera.look_at = look

    def show_design(self) -> None:
        """Draw the session's design in the scene if it is not drawn yet, and the selected
        person's arm (under the lock)."""
        with self.lock:
            design = self.state.design
            if self.view is None:
                return
            if self.view.design != design:
                scene = self.scenes.of(design)
                self.view.set_design(scene, design)
                self.scene = scene
                self.view.set_layout(self.state.layout)
                self.tabs.layout.redraw_costmap()
            self.show_body()

    def body_shown(self) -> bool:
        """Whether the view draws the selected person's body (under the lock)."""
        from studio.sim.scene import body_of

        return self.drawing is not None and self.drawing.scene.body == body_of(
            self.state.selected)

    def show_body(self) -> None:
        """Draw the selected person's arm: their scene (1-5 s the first time) and drawing
        are built in the body worker, then drawn if that person is still selected."""
        with self.lock:
            if self.view is None or self.body_shown():
                return
            design, person = self.state.design, self.state.selected

        def job():
            from studio.app.arm import get_drawing
            return get_drawing(self.scenes.of(design, person))

        def done(out) -> None:
            with self.lock:
                if isinstance(out, Exception):
                    self.tabs.layout.people.say(f"The arm of {person.name!r} could not be "
                                                f"built: {out}", "error")
                    return
                if self.state.design != design or self.state.selected != person:
                    return                 # another person or design since; theirs follows
                self.drawing = out
                self.view.set_body(out)
                self.tabs.replay.draw_frame()

        self.body_worker.submit(job, done)

    def check_design(self) -> None:
        """Check the session's design in the design worker (``design check``'s text and the
        job methods that run on it: counting a constrained design's layouts can take a
        while), then show both if the design is still the session's."""
        with self.lock:
            design = self.state.design

        def job():
            from studio.app.jobs import job_methods
            from studio.design.describe import check_report
            return design, check_report(design)[1], job_methods(design)

        def done(out) -> None:
            with self.lock:
                if isinstance(out, Exception):
                    self.tabs.design.show_check(f"The design could not be checked: {out}")
                    return
                checked, text, methods = out
                if checked == self.state.design:
                    self.tabs.design.show_check(text)
                    self.tabs.jobs.redraw_methods(methods)

        self.design_worker.submit(job, done)

    def maps_idle(self) -> bool:
        """Neither the cost map nor the placement map is being computed."""
        return self.costmap_worker.idle() and self.placement_worker.idle()

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """True once the evaluation of the current layout is shown, the design is checked and
        the selected person's arm is drawn (for tests and the bench)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if not self.state.evaluating and self.state.evaluation_key == self.state.key \
                        and self.design_worker.idle() and self.body_worker.idle() \
                        and (self.view is None or self.body_shown()):
                    return True
            time.sleep(0.01)
        return False

    # -- life cycle ----------------------------------------------------------------------
    def _load_scene(self) -> None:
        """The scene thread: build the design's MuJoCo scene and draw it; stops early when asked."""
        try:
            from studio.app.arm import get_drawing
            from studio.app.view import SceneView

            with self.lock:
                design, person = self.state.design, self.state.selected
            scene = self.scenes.of(design)
            if self.stopping.is_set():
                return
            drawing = get_drawing(self.scenes.of(design, person))
            if self.stopping.is_set():
                return
            view = SceneView(self.server, scene, drawing, design)
            view.on_drag(self.tabs.layout.on_drag)
            view.build()
            with self.lock:
                self.scene, self.drawing, self.view = scene, drawing, view
                self.show_design()           # the design changed while the scene was built
            for tab in self.tabs:
                tab.on_scene_ready()
            self.gui_status.content = "Scene ready: drag a button, or pick its cell below."
        except Exception as exc:   # shown on the page; the rest of the studio still works
            traceback.print_exc()
            self.load_error = f"{type(exc).__name__}: {exc}"
            self.gui_status.content = f"**The scene could not be built:** {self.load_error}"
        finally:
            self.scene_ready.set()

    def stop(self) -> None:
        """Stop everything: threads, workers, job processes (marked interrupted), viser."""
        from studio.app.service import quiet_stdout

        self.stopping.set()
        for t in self._threads:
            t.join(timeout=THREAD_JOIN_S)
        self._scene_thread.join(timeout=SCENE_JOIN_S)
        self.eval_worker.stop()
        self.side_worker.stop()
        self.costmap_worker.stop()
        self.placement_worker.stop()
        self.design_worker.stop()
        self.body_worker.stop()
        self.job_manager.shutdown()
        try:
            with quiet_stdout():
                self.server.stop()
        finally:
            self.store.close()


# -- serve ---------------------------------------------------------------------------------
def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _check_address(host: str, port: int, allow_remote: bool) -> None:
    if not is_loopback(host):
        if not allow_remote:
            raise StudioError(f"--host {host} is not a loopback address: anyone on the network "
                              "could use this studio (start jobs, write under sessions/); pass "
                              "--allow-remote to do this on purpose")
        sys.stderr.write(f"warning: the studio is reachable from the network on {host}:{port}; "
                         "it has no login. Stop it with Ctrl+C when done.\n")
    if not 0 <= port <= 65535:
        raise StudioError(f"--port {port} is not a port number; expected 0-65535")


def _design(design: str | None):
    """The design file (or built-in name) to open, checked before anything starts."""
    if design is None:
        return None
    from studio.design.design import load_design

    d = load_design(design)
    return d


def serve(host: str = "127.0.0.1", port: int = 8080, open_browser: bool = True,
          allow_remote: bool = False, sessions_dir: str | None = None,
          design: str | None = None) -> None:
    """Run the studio until Ctrl+C (SIGINT) or SIGTERM, stop it cleanly, and return.

    Binds to loopback unless ``allow_remote``. ``design``: a design file (TOML or JSON) or
    built-in name to open (default: the method's three-button design); a malformed one is
    refused (DesignError, one line) before the studio starts. A requested stop returns normally, so
    ``python -m studio serve`` exits with status 0 after it. Right after checking its
    arguments, serve installs ``StopSignal`` (before it imports viser or builds the
    scene): from then on a SIGINT or SIGTERM at any moment (during the start-up, while
    the scene builds, while jobs run, again while stopping) only asks for the stop. Then
    serve prints "stopping the studio...", stops the threads and workers, terminates
    running jobs and marks them interrupted in the store, stops the web server, and
    returns. (A signal that reaches the process before Python runs any of the studio's
    code, i.e. during the interpreter's own start-up, ends it by the signal's default
    action, before anything was opened or written.)
    """
    _check_address(host, port, allow_remote)
    stop = StopSignal().install()
    app = None
    try:
        opened = _design(design)
        if not stop.requested:
            app = StudioApp(host=host, port=port, sessions_dir=sessions_dir, design=opened,
                            design_source=design)
        if app is not None and not stop.requested:
            if app.port != port:
                print(f"port {port} is taken; using {app.port}", flush=True)
            print(f"Fatigue Studio: {app.url}  (Ctrl+C to stop)", flush=True)
            d = app.state.design
            print(f"design {d.name!r} ({app.state.design_source}): {d.n_buttons} buttons on a "
                  f"{d.canvas.rows} x {d.canvas.cols} grid", flush=True)
            if app.interrupted_at_start:
                print(f"{app.interrupted_at_start} job(s) cut off by the last stop are marked "
                      "interrupted", flush=True)
            if open_browser:
                threading.Thread(target=webbrowser.open, args=(app.url,), daemon=True).start()
            stop.wait()
        print("stopping the studio...", flush=True)
    finally:
        if app is not None:
            app.stop()
