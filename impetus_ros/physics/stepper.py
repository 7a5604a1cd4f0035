"""Runs step calls: how many substeps, recorded graphs of whole steps replayed, the cell order's
cadence, and the one read-back of a call's outcome (faults, fastest travel, drops, rebuilds)."""
from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
import warp as wp

from . import collider_calls, limits
from .contact_law import critical_dt
from .faults import NO_FAULT
from .neighbours.slots import SlotsGrid
from .scene import SceneError
from .state import State, leading
from .kernels.flags import RELEASE_BIT
from .kernels.status import INT_MAX, STATUS_FIELDS, make_status_kernel
from .kernels.step import BLOCK_DIM, FAST_MATH, Variant
from .register_cap import AUTO
from .step_call import MAX_PENDING

log = logging.getLogger("impetus_ros.physics")

# Automatic substeps keep the step at this fraction of the stable limit of the stiffest contact:
# a particle in a pile feels several springs at once, which lowers the limit below the one-spring value.
STABILITY_SAFETY = 0.5
# Radii of the smallest particle a pair may close in by per substep: a quarter of the hard core,
# so nothing tunnels and a fast impact's bounce off the hard core is resolved in several substeps.
MAX_TRAVEL = 0.125
MAX_SUBSTEPS = limits.MAX_SUBSTEPS
# Particle state is put back in cell order once the neighbour list was rebuilt this often since
# the last time (each rebuild: some particle moved half the skin)
REORDER_AFTER_REBUILDS = 16
# Recorded graphs of whole steps: the most steps one graph holds, and the graphs kept (a step
# call of n steps replays graphs of the powers of two that sum to n)
GRAPH_STEPS = 64
GRAPH_CACHE = 32
# A chunk of steps is recorded once it has run this often with the same settings: recording costs
# several plain runs, so a chunk size a call uses only once is not worth it
RECORD_AFTER = 2


@dataclass(frozen=True)
class LaunchSettings:
    """How the step is launched; but for fast_math and colliders_out_of_line on CUDA, none of it
    changes the physics, bit for bit.

    graphs: record each step call's launches once as a graph (CUDA graph; Warp's CPU capture) and
    replay it, instead of one Python launch per kernel; None: on CUDA only (on the CPU recording
    costs more than replaying saves, but for the tiniest scenes). max_registers and block_dim: the
    step kernel's register cap (AUTO: chosen for the launch, see register_cap.py) and threads a
    block on CUDA; fast_math: CUDA's fast division and square root in the step kernel, a few ulp
    from IEEE's (see kernels/step.py; the CPU ignores all three). colliders_out_of_line: the
    step kernel's collider code called out of line or inlined (True, False, or AUTO: chosen for the
    scene, see collider_calls.py; on CUDA the two may round differently)."""
    graphs: bool | None = None
    max_registers: int | str | None = AUTO
    block_dim: int = BLOCK_DIM
    fast_math: bool = FAST_MATH
    colliders_out_of_line: bool | str = AUTO

    def __post_init__(self):
        collider_calls.checked(self.colliders_out_of_line)  # a wrong value is refused here, with why


class Stepper:
    """Owns the two State buffers (``a`` is the current one) and advances them with a Solver."""

    def __init__(self, model, settings, solver, launch: LaunchSettings):
        self.model, self.settings, self.solver = model, settings, solver
        self.a = State(model.n_all, model.precision, model.device)
        self.b = State(model.n_all, model.precision, model.device)
        self.use_graphs = launch.graphs if launch.graphs is not None else model.device.startswith("cuda")
        # see make_status_kernel
        self._status = wp.zeros(STATUS_FIELDS + 6 * model.colliders.count, dtype=wp.float64, device=model.device)
        self._status_launch = None  # the status kernel's recorded launch (_queue_status)
        self._cuda = wp.get_device(model.device).is_cuda
        # step calls launched whose status is not read yet, oldest first: (host copy, event, call)
        self._pending = deque()
        self._spare = []  # (host buffer, event) for status copies (pinned memory on CUDA)
        self.settled = 0  # step calls whose status has been read
        self.launched = 0
        self.epoch = 0  # counts resets and loads: a call launched before one has no outcome to read
        self.fault = NO_FAULT  # the last status read: step, particle, kind
        self._graphs = {}  # recorded graphs of steps (see _replay), oldest first
        self._runs = {}  # how often each chunk of steps ran before it was recorded
        self._loaded = set()  # (variant, moving) run once without a graph: its kernels are loaded
        self.reorder_due = False
        self._builds_at_reorder = 0
        self.max_speed = 0.0
        self.dropped = 0
        self.base_substeps = self.choose_substeps(model.scene.substeps, settings.dt)
        self.substeps = self.base_substeps

    @property
    def dt_sub(self) -> float:
        return self.settings.dt / self.substeps

    @property
    def recorded_graphs(self) -> int:
        return len(self._graphs)

    def forget_graphs(self):
        """Drop the recorded graphs (the step kernel they launch was replaced)."""
        self._graphs.clear()
        self._runs.clear()

    # ---- how many substeps --------------------------------------------------------------------
    def stable_dt(self, restitution: float | None = None) -> float:
        """Stable step of the stiffest contact (dem), at the world's restitution or the one given
        (the damping it implies lowers the limit); infinite for the impulse solver."""
        model, settings = self.model, self.settings
        if model.scene.solver != "dem" or model.n_all == 0:
            return math.inf
        m = float(model.mass_all.min())
        r = model.r_min  # the lightest and the smallest: the stiffest contacts of either law
        walls = bool(model.num_planes or model.colliders.count)
        own_e = [float(c.restitution) for c in model.colliders.specs if np.isfinite(c.restitution)]
        limit = math.inf
        for law in settings.laws(restitution):
            if law.wall and not walls:
                continue
            # two of the lightest particles (a pair's stiffest contact needs particle contacts)
            m_eff, r_eff = (m, r) if law.wall or not model.has_pairs else (0.5 * m, 0.5 * r)
            k = settings.stiffest(law, m_eff, r_eff)
            # a collider's own restitution damps its contacts (a table holds it already)
            es = [law.e] + (own_e if law.wall and settings.table is None else [])
            limit = min([limit] + [critical_dt(k, m_eff, settings.zeta(e)) for e in es])
        return limit

    def choose_substeps(self, requested: int | None, dt: float,
                        restitution: float | None = None, quiet: bool = False) -> int:
        """Substeps for ``dt``: the requested count if it is stable, else automatic; SceneError
        (key world.dt) when no count up to MAX_SUBSTEPS is stable."""
        limit = self.stable_dt(restitution)
        need = dt / limit if math.isfinite(limit) else 0.0
        st = self.settings
        law = (f"hertz_mindlin, E {st.youngs_modulus:g} Pa at an impact of {st.v_cap:g} m/s" if st.hertz
               else f"stiffness {st.stiffness:g}")
        if requested is not None:
            if need > requested:
                raise SceneError(
                    f"world.dt: dt/substeps = {dt / requested:.3g} s exceeds the stable limit "
                    f"{limit:.3g} s of the stiffest contact ({law}, lightest "
                    f"mass {self.model.mass_all.min():.3g} kg); use substeps >= {math.ceil(need)} or 'auto'")
            return requested
        n = max(1, math.ceil(need / STABILITY_SAFETY)) if need < 1e12 else math.inf
        if n > MAX_SUBSTEPS:
            raise SceneError(
                f"world.dt: dt {dt:.3g} s needs {n:.3g} substeps of the stable limit {limit:.3g} s "
                f"({law}, lightest mass {self.model.mass_all.min():.3g} kg), more than "
                f"{MAX_SUBSTEPS}: lower dt or the stiffness"
                f"{' (or world.max_separation_speed)' if st.hertz else ''}, or raise the lightest mass")
        if n > 1 and not quiet:
            log.info("dt %.3g s is above %.0f%% of the stable limit %.3g s: running %d substeps of %.3g s",
                     dt, 100 * STABILITY_SAFETY, limit, n, dt / n)
        return n

    def speed_substeps(self):
        """Substeps so that no two bodies close in by more than MAX_TRAVEL radii per substep:
        beyond that a fast pair can pass through each other between two contact checks, or
        bounce off the hard core too coarsely to keep its restitution."""
        collider = self.model.colliders.fastest_surface()
        v_rel = self.max_speed + max(self.max_speed, collider)
        # In floats until capped: an absurd speed must not overflow the integer conversion (a
        # runaway state is reported by the kernel's fault flag, not by an OverflowError here).
        need_f = v_rel * self.settings.dt / (MAX_TRAVEL * self.model.r_min)
        need = math.ceil(need_f) if need_f <= MAX_SUBSTEPS else MAX_SUBSTEPS + 1
        n = max(self.base_substeps, min(max(need, 1), MAX_SUBSTEPS))
        if n != self.substeps:
            log.info("fastest closing speed %.3g m/s: %d substeps of dt (%s)", v_rel, n,
                     f"no pair closes in by more than {MAX_TRAVEL:g} radii per substep" if need <= MAX_SUBSTEPS
                     else f"capped at {MAX_SUBSTEPS}: contacts may be missed")
        self.substeps = n

    # ---- a saved world ------------------------------------------------------------------------
    def host_state(self) -> dict:
        """What the next step call depends on besides the device arrays (its substeps, the
        cell order's cadence)."""
        self.settle()
        return {"base_substeps": self.base_substeps, "substeps": self.substeps, "max_speed": self.max_speed,
                "reorder_due": self.reorder_due, "builds_at_reorder": int(self._builds_at_reorder),
                "dropped": self.dropped}

    def restore_host_state(self, d: dict, substeps: bool = True):
        """Back to a ``host_state``; ``substeps`` False keeps this world's own (a new dt)."""
        self.settle()  # a pending call's status must not land on the restored state
        self.epoch += 1
        if substeps:
            self.base_substeps, self.substeps = int(d["base_substeps"]), int(d["substeps"])
        self.max_speed, self.reorder_due = float(d["max_speed"]), bool(d["reorder_due"])
        self._builds_at_reorder, self.dropped = int(d["builds_at_reorder"]), int(d["dropped"])
        self.fault = NO_FAULT

    # ---- start ----------------------------------------------------------------------------------
    def reset(self):
        """Back to the scene's initial state (see World.reset)."""
        self.settle()  # a pending call's status must not land on the reset state
        self.epoch += 1
        model, solver, s = self.model, self.solver, self.model.scene
        a, np_dtype, n = self.a, model.np_dtype, model.count
        if solver.cell_order is not None:  # back to scene order, then sorted at the first step
            solver.cell_order.reset()
            model.constants.reset()
            self.reorder_due = True
            self._builds_at_reorder = 0
        if solver.neighbours is not None:
            solver.neighbours.builds.zero_()
        for array, values in ((a.x, s.position), (a.v, s.velocity), (a.w, s.angular_velocity),
                              (a.q, s.orientation)):
            leading(array, n).assign(values.astype(np_dtype))
        if model.bodies is not None:
            model.bodies.reset()
            model.bodies.place(a, model.constants.inv_mass, model.constants.inv_mass_t)
        # every particle starts released; the dry run below keeps that where an initial overlap holds
        # more spring energy than RELEASE_END of the cap (an overlap no approach made)
        a.ncontact.fill_(int(RELEASE_BIT))
        if solver.neighbours is not None:
            solver.neighbours.fit(a.x, model.n_all)
        a.stale.fill_(1)
        solver.history.reset()
        solver.bad.assign(np.array(NO_FAULT, dtype=np.int32))
        self.fault = NO_FAULT
        solver.penetration.zero_()
        a.clock.zero_()
        self.b.clock.zero_()
        speeds = np.linalg.norm(s.velocity, axis=1) if n else np.zeros(1)
        self.max_speed = max(float(speeds.max()), model.bodies.max_speed() if model.bodies else 0.0)
        self.dropped = 0
        model.colliders.reset(0.0)
        model.colliders.upload()
        self._count_initial_contacts()

    def _count_initial_contacts(self):
        """A dry run into the spare buffer: the first step then splits its limits over the
        initial contacts like every later step does."""
        model, solver, a = self.model, self.solver, self.a
        if model.n_all and (model.has_pairs or model.num_planes or model.colliders.count):
            solver.eval_step(solver.variant(), a, self.b, self.dt_sub, update=False)
            wp.copy(a.ncontact, self.b.ncontact)
            solver.penetration.zero_()
            if model.bodies is not None:
                model.bodies.clear_loads()
            # a bad initial state is the first real step's to report (in that step's order of
            # the particles: the first step may put them in cell order)
            solver.bad.assign(np.array(NO_FAULT, dtype=np.int32))
        else:
            a.ncontact.zero_()

    # ---- a step call ----------------------------------------------------------------------------
    def run(self, n: int, wait: bool = True) -> int:
        """``n`` steps of the current settings (the caller chose the substeps); returns the
        call's number. ``wait`` False: return once launched; the call's status is read by
        ``settle`` (the host's view of faults, speeds, rebuilds and wrench sums lags until then)."""
        solver = self.solver
        if solver.cell_order is not None and self.reorder_due:  # nothing pending: settle_before_launch
            solver.reorder(self.a, self.b)
            self.reorder_due = False
        solver.travel.zero_()
        self.model.colliders.upload()
        var = solver.variant()
        moving = self.model.colliders.moving
        done = 0
        if not (self.use_graphs and (var, moving) in self._loaded):
            # plain launches; with graphs only the first step of a variant (it loads the kernels)
            done = min(n, 1) if self.use_graphs else n
            for _ in range(done):
                self._one_step(var, moving)
            if done:
                self._loaded.add((var, moving))
        while done < n:
            chunk = min(GRAPH_STEPS, 1 << (n - done).bit_length() - 1)
            self._replay(var, moving, chunk)
            done += chunk
        self._queue_status()
        if wait:
            self.settle()
        return self.launched

    def _one_step(self, var: Variant, moving: bool):
        """One step's launches: its substeps (the last one counts the step on the device)."""
        dt = self.dt_sub
        for k in range(self.substeps):
            self.solver.substep(var, self.a, self.b, dt, moving, last=k == self.substeps - 1)
            self.a, self.b = self.b, self.a

    def _replay(self, var: Variant, moving: bool, steps: int):
        """``steps`` steps from a recorded graph: run plainly the first RECORD_AFTER times, then
        recorded (recording runs nothing) and launched. Everything a step reads that may change
        between calls (collider poses, the bounce tables, body states) lives in device arrays the
        graph reads; the kernels' scalar arguments (the uniform grain's too) are part of the key."""
        key = (var, moving, steps, self.substeps, id(self.a), self.settings.key(self.dt_sub),
               self.solver.uniform_grain())
        graph = self._graphs.pop(key, None)
        if graph is None and self._runs.get(key, 0) < RECORD_AFTER:
            self._runs[key] = self._runs.get(key, 0) + 1
            if len(self._runs) > 16 * GRAPH_CACHE:
                self._runs.clear()
            for _ in range(steps):
                self._one_step(var, moving)
            return
        if graph is None:
            graph = self._record_and_launch(var, moving, steps)
        else:
            if steps * self.substeps % 2:
                self.a, self.b = self.b, self.a
            wp.capture_launch(graph)
        self._graphs[key] = graph
        while len(self._graphs) > GRAPH_CACHE:
            self._graphs.pop(next(iter(self._graphs)))

    def _record_and_launch(self, var: Variant, moving: bool, steps: int):
        """Record ``steps`` steps as a graph (recording runs nothing), then launch it (the first
        launch instantiates it)."""
        a, b = self.a, self.b
        neighbours = self.solver.neighbours
        try:
            with wp.ScopedCapture(device=self.model.device, force_module_load=False) as capture:
                for _ in range(steps):
                    self._one_step(var, moving)  # swaps the buffers as the replay will
            wp.capture_launch(capture.graph)
        except RuntimeError as exc:
            if neighbours is None or not neighbours.conditional:
                raise
            # a driver that cannot make the conditional rebuild node: record without it (the
            # failed launch ran nothing)
            neighbours.no_conditional(str(exc).splitlines()[0][:200])
            self.a, self.b = a, b
            return self._record_and_launch(var, moving, steps)
        return capture.graph

    def _queue_status(self):
        """Everything a step call reports back, gathered by the status kernel and copied to the
        host behind the call's steps (one copy a call; on CUDA asynchronous, into pinned memory)."""
        solver, model = self.solver, self.model
        cols = model.colliders
        if self._status_launch is None:  # its arrays are the World's for good: packed once
            slots = isinstance(solver.grid, SlotsGrid)  # only a slots grid drops particles
            dropped = solver.grid.dropped_arr if slots else solver.dummy_i32
            builds = solver.neighbours.builds if solver.neighbours is not None else solver.dummy_i32
            self._status_launch = wp.launch(
                make_status_kernel(model.precision), dim=max(1, cols.count), device=model.device, record_cmd=True,
                inputs=[solver.bad, solver.travel, dropped, builds, cols.count, cols.impulse_d, cols.moment_d,
                        self._status])
        self._status_launch.launch()
        if self._spare:
            host, event = self._spare.pop()
        else:
            host = wp.empty(self._status.shape, dtype=wp.float64, device="cpu", pinned=self._cuda)
            event = self._new_event()
        wp.copy(host, self._status)
        self._record(event)
        self.launched += 1
        self._pending.append((host, event, self.launched, self.dt_sub))

    def settle_before_launch(self):
        """What a new call needs read first: the calls the device has finished (no wait), the
        oldest past MAX_PENDING, and every pending one when a reorder is due (a pending call's
        fault names a slot of the order it ran in, and is raised before anything launches)."""
        self.settle(ready_only=True)
        if self.pending >= MAX_PENDING:
            self.settle(through=self.launched - MAX_PENDING + 1)
        if self.reorder_due:
            self.settle()

    @property
    def pending(self) -> int:
        """Step calls launched whose status has not been read."""
        return len(self._pending)

    def settle(self, through: int | None = None, ready_only: bool = False):
        """Read the status of the pending step calls, oldest first, through call number
        ``through`` (None: all); ``ready_only``: only those the device has finished (no wait)."""
        while self._pending and (through is None or self._pending[0][2] <= through):
            host, event, call, dt_sub = self._pending[0]
            if ready_only and not self._ready(event):
                return
            self._wait(event)
            self._pending.popleft()
            self._take_status(host.numpy().copy(), dt_sub)
            self._spare.append((host, event))
            self.settled = call

    # The status copy's completion: a CUDA event behind the copy; on the CPU the copy is done
    # when wp.copy returns (no event). Tests stand in a device that is still busy here.
    def _new_event(self):
        return wp.Event(self.model.device) if self._cuda else None

    def _record(self, event):
        if event is not None:
            wp.get_device(self.model.device).stream.record_event(event)

    @staticmethod
    def _ready(event) -> bool:
        return event is None or event.is_complete

    @staticmethod
    def _wait(event):
        if event is not None:
            wp.synchronize_event(event)

    def _take_status(self, status: np.ndarray, dt_sub: float):
        """One call's status (``dt_sub``: the substep it ran with)."""
        solver, model = self.solver, self.model
        step, i, kind, travel, drops, rebuilds = status[:STATUS_FIELDS]
        model.colliders.take_sums(status[STATUS_FIELDS:].reshape(-1, 2, 3))
        if step != INT_MAX and i < model.count:  # a fault names the particle, not its slot
            ids = solver.slot_ids()  # a copy of every slot's id: only when there is a fault
            if ids is not None:
                i = ids[int(i)]
        if self.fault == NO_FAULT:  # the first read stands: a later one maps the slot through a later order
            self.fault = (int(step), int(i), int(kind))
        if solver.cell_order is not None and rebuilds - self._builds_at_reorder >= REORDER_AFTER_REBUILDS:
            self.reorder_due = True
            self._builds_at_reorder = rebuilds
        self.max_speed = float(travel) / dt_sub
        if isinstance(solver.grid, SlotsGrid):
            self.dropped = int(drops)
