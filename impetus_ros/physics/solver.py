"""The contact solver: one substep is the neighbour refresh, the fused step kernel (contacts and
integration, state_in -> state_out) and, with rigid bodies, their integration and the placing of
their spheres. Launches are recorded once per buffer pair and replayed with only the scalars
that changed re-packed."""
from __future__ import annotations

import numpy as np
import warp as wp

from .contact_history import ContactHistory
from .kernels.history import make_carry_kernel
from .material_table import rolling_resistance
from .neighbours.cell_order import CellOrder
from .faults import NO_FAULT
from .neighbours.slots import SlotsGrid
from .kernel_args import arg_structs, fill
from . import collider_calls, register_cap
from .neighbours.verlet import SKIN_FRACTION, NeighbourList, capacity_for
from .scene import SceneError
from .state import State
from .kernels.step import Variant, make_step_kernel

PAIR_CAPACITY = 1 << 16  # contact_pairs' buffer


def make_slots_grid(model) -> SlotsGrid:
    scene = model.scene
    cfg = scene.slots
    cell = cfg.cell_size or 2.0 * model.r_max
    if cell < 2.0 * model.r_max:
        raise SceneError(f"world.slots_grid.cell_size: must be >= the largest diameter "
                         f"({2.0 * model.r_max:g}) for a 27-cell search, got {cell:g}")
    dims = np.array(cfg.dims)
    if cfg.lower is not None:
        lower = np.array(cfg.lower)
    else:  # centred on the initial particles (and bodies)
        x = scene.position
        if scene.bodies is not None:
            x = np.concatenate([x, scene.bodies.position])
        centre = 0.5 * (x.min(axis=0) + x.max(axis=0))
        lower = centre - 0.5 * dims * cell
    return SlotsGrid(cfg.dims, cfg.slots_per_cell, lower, cell, model.precision, model.device)


class Solver:
    """Steps a Model's particles from one State buffer into the other (``substep``)."""

    # Step-kernel arguments that can change between launches; the rest are fixed per buffer pair.
    VARYING = ("law", "tick")

    def __init__(self, model, settings, launch):
        self.model, self.settings, self.launch = model, settings, launch
        dev, n = model.device, model.count
        self.max_registers = register_cap.resolve(launch.max_registers, model.n_all, launch.block_dim,
                                                  wp.get_device(dev))
        self._out_of_line = None  # collider code out of line: chosen at the first step kernel (collider_calls)
        self.grid = None
        self.neighbours = None
        if model.has_pairs:
            scene = model.scene
            if scene.neighbours == "verlet_list":  # it builds its own bucket grid
                skin = SKIN_FRACTION * float(model.radius_all.min())
                self.neighbours = NeighbourList(model.n_all, skin, model.r_max, model.precision,
                                                dev, bodies=model.bodies is not None,
                                                capacity=capacity_for(model.r_min, model.r_max))
            else:
                self.grid = make_slots_grid(model)
        self.cell_order = None
        if self.neighbours is not None and n > 1:
            self.cell_order = CellOrder(n, model.n_all, model.precision, dev)
        # dem's contacts keep their springs (friction can be turned on while it runs)
        dem = model.scene.solver == "dem"
        # (a listed contact's history at its list entry: contact_history.py)
        self.history = ContactHistory(model.n_all if dem else 0, model.precision, dev,
                                      rolling=dem and rolling_resistance(model.scene),
                                      entries=self.neighbours.capacity if dem and self.neighbours else 0)
        if self.history.entries:
            self.neighbours.carry_with(self._carry_launch)
        self.penetration = wp.zeros(max(model.n_all, 1), dtype=model.scalar, device=dev)
        self.bad = wp.array(list(NO_FAULT), dtype=wp.int32, device=dev)  # step, particle, kind
        self.travel = wp.zeros(1, dtype=model.scalar, device=dev)
        self.pairs = wp.zeros(1, dtype=wp.vec2i, device=dev)
        self.pair_count = wp.zeros(1, dtype=wp.int32, device=dev)
        self.dummy_i32 = wp.zeros(1, dtype=wp.int32, device=dev)
        self._dummy_2d = wp.zeros((1, 1), dtype=wp.int32, device=dev)
        self._dummy_dims = wp.zeros(1, dtype=wp.vec3i, device=dev)
        self._dummy_vec3 = wp.zeros(1, dtype=model.vec3, device=dev)
        # the step's BodyArgs (its arrays are fixed; without bodies, dummies no sphere refers to)
        body_structs = arg_structs(model.precision).bodies
        self.body_args = (model.bodies.kernel_args(body_structs) if model.bodies is not None else fill(
            body_structs, first_sphere=model.count, sphere_body=self.dummy_i32,
            x=self._dummy_vec3, force=self._dummy_vec3, torque=self._dummy_vec3,
            touching=self.dummy_i32))
        self._launches = {}  # recorded step launches, per (variant, source, destination buffer)
        # the material table (a one-entry dummy where the scene has none)
        self._table = settings.table if settings.table is not None else wp.zeros(
            1, dtype=arg_structs(model.precision).material, device=dev)

    def _carry_launch(self, stale: wp.array):
        """The recorded launch that moves the listed contacts' histories to a rebuilt list."""
        nb, h = self.neighbours, self.history
        return wp.launch(make_carry_kernel(self.model.precision, h.rolling), dim=self.model.n_all,
                         inputs=[stale, h.entries, nb.count, nb.items, nb.fresh_count, nb.fresh_items,
                                 h.kernel_args(arg_structs(self.model.precision).history)],
                         device=self.model.device, record_cmd=True)

    # ---- what a step runs ---------------------------------------------------------------------
    def variant(self, record_pairs: bool = False) -> Variant:
        model, settings = self.model, self.settings
        planes = model.num_planes > 0
        colliders = model.colliders
        kinds = colliders.kinds
        laws = settings.laws()
        return Variant(
            solver=model.scene.solver, precision=model.precision,
            planes=planes, colliders=kinds, particles=model.has_pairs,
            friction=(max(law.mu for law in laws) > 0.0 or any(
                float(c.friction) > 0.0 for c in colliders.specs if np.isfinite(c.friction)))
            and (planes or bool(kinds) or model.has_pairs),  # needs a contact
            neighbours=model.scene.neighbours if model.has_pairs else "none",
            record_pairs=record_pairs, bodies=model.bodies is not None,
            materials=settings.table is not None,
            hertz=model.scene.solver == "dem" and settings.contact_model == "hertz_mindlin",
            rolling=self.history.rolling, uniform=self.uniform_grain() is not None)

    def uniform_grain(self):
        """The (radius, inverse mass, inverse inertia, tangential inverse mass) every particle
        has, where all have the same (the step kernel then takes it as an argument instead of
        reading each neighbour's); None otherwise, and always with bodies (the body pass
        rewrites its spheres' masses every substep)."""
        return self.model.constants.uniform_row if self.model.bodies is None else None

    @property
    def stages(self) -> list[str]:
        """Names of the passes one step runs, in order."""
        if self.model.n_all == 0:
            return []
        if self.neighbours is not None:  # it builds its own grid, when it rebuilds
            stages = [self.neighbours.name]
        else:
            stages = [self.grid.name] if self.grid is not None else []
        stages.append(self.variant().name)
        if self.model.bodies is not None:
            stages += ["integrate_bodies", "place_body_spheres"]
        return stages

    # ---- stepping -----------------------------------------------------------------------------
    def substep(self, var: Variant, src: State, dst: State, dt: float, moving: bool, last: bool):
        """One substep src -> dst (the caller swaps the buffers); ``last`` counts the step."""
        model = self.model
        if model.n_all:
            self.eval_step(var, src, dst, dt, tick=int(last))
        if model.bodies is not None:
            c = model.constants
            model.bodies.integrate(self.settings.gravity, dt, src.clock, self.bad, self.travel)
            model.bodies.place(dst, c.inv_mass, c.inv_mass_t)
            if self.neighbours is not None:
                self.neighbours.flag_spheres(dst.x, model.count, dst.stale)
        if moving:
            model.colliders.advance_device(dt)

    def eval_step(self, var: Variant, src: State, dst: State, dt: float, cache: bool = True,
                  tick: int = 0, update: bool = True):
        """The neighbour refresh and the step kernel, src -> dst; ``update`` False: the contact
        history is read, not changed (a dry run)."""
        if self.neighbours is not None:  # builds its own grid, only when the list is rebuilt
            self.neighbours.refresh(src.x, self.model.constants.radius, src.stale, dst.stale,
                                    self.body_args, cache=cache)
        elif self.grid is not None:
            self.grid.build(src.x)
        varying = self._varying_args(dt)
        varying["tick"] = int(tick)
        key = (var, id(src), id(dst), update)
        cmd = self._launches.get(key) if cache else None
        if cmd is None:
            args = self._fixed_args(src, dst, update)
            args.update(varying)
            kernel = self.step_kernel(var, src)
            names = [a.label for a in kernel.adj.args]
            cmd = wp.launch(kernel, dim=self.model.n_all, device=self.model.device,
                            inputs=[args[n] for n in names], record_cmd=True,
                            block_dim=self.launch.block_dim)
            cmd.index = {n: names.index(n) for n in self.VARYING}
            if cache:
                self._launches[key] = cmd
        else:  # replay the recorded launch: re-pack only what may have changed (cheaper)
            for name, value in varying.items():
                cmd.set_param_at_index(cmd.index[name], value)
        cmd.launch()

    def step_kernel(self, var: Variant, src: State):
        """The step kernel this world launches for ``var`` (src: see colliders_out_of_line)."""
        return make_step_kernel(var, self.max_registers, self.launch.fast_math,
                                self.colliders_out_of_line(src))

    def colliders_out_of_line(self, src: State) -> bool:
        """Whether the step kernel calls its collider code out of line (collider_calls.py):
        chosen once, at the first step kernel (the world's construction counts its initial
        contacts with one), from the colliders' kinds and, where that decides, from where ``src``
        has the particles and the colliders are posed."""
        if self._out_of_line is None:
            model = self.model
            self._out_of_line = collider_calls.resolve(
                self.launch.colliders_out_of_line,
                lambda: collider_calls.near_fraction(src.x, model.constants.radius, model.colliders,
                                                     model.precision),
                model.colliders.kinds)
        return self._out_of_line

    def keep_colliders_out_of_line(self, saved) -> bool:
        """A saved world's choice (None: saved before there was one), kept where the launch
        settings leave it to AUTO, so the loaded world runs the kernel it ran (on CUDA the two
        may round differently). True if that changed the kernel: recorded launches are dropped."""
        if saved is None or self.launch.colliders_out_of_line != collider_calls.AUTO:
            return False
        if self._out_of_line == bool(saved):
            return False
        self._out_of_line = bool(saved)
        self._launches.clear()
        return True

    def _varying_args(self, dt: float) -> dict:
        model, s = self.model, self.settings
        S = model.scalar
        # A resting contact's approach speed is what gravity adds in one step: no bounce from it.
        v_rest = 2.0 * float(np.linalg.norm(s.gravity)) * dt
        moduli = {name: S(value) for name, value in s.moduli.items()}
        grain = model.vec4(*(self.uniform_grain() or (0.0, 0.0, 0.0, 0.0)))
        law = fill(arg_structs(model.precision).law, k=S(s.stiffness), kt_ratio=S(s.kt_ratio),
                   mu_roll=S(s.rolling_friction), zeta=S(s.zeta()), e=S(s.restitution),
                   mu=S(s.friction), gravity=model.vec3(*s.gravity), dt=S(dt), v_cap=S(s.v_cap),
                   v_rest=S(v_rest), bounce=s.bounce, table=self._table, columns=s.columns,
                   plane_column=s.columns - 1 - model.colliders.count, grain=grain, **moduli)
        return {"law": law}

    def _fixed_args(self, src: State, dst: State, update: bool = True) -> dict:
        model = self.model
        S, c = model.scalar, model.constants
        structs = arg_structs(model.precision)
        return {
            "src": fill(structs.particles, x=src.x, v=src.v, w=src.w, q=src.q, ncontact=src.ncontact,
                        clock=src.clock, radius=c.radius, inv_mass=c.inv_mass,
                        inv_inertia=c.inv_inertia, inv_mass_t=c.inv_mass_t, material=c.material),
            "dst": fill(structs.outputs, x=dst.x, v=dst.v, w=dst.w, q=dst.q, ncontact=dst.ncontact,
                        clock=dst.clock, stale=dst.stale, penetration=self.penetration,
                        bad=self.bad, travel=self.travel),
            "planes": model.planes, "num_planes": model.num_planes,
            "col": model.colliders.kernel_args(structs.colliders),
            "slots": self._slot_args(structs.slots),
            "bod": self.body_args,
            "nbr": (self.neighbours.kernel_args(structs.neighbours) if self.neighbours else fill(
                structs.neighbours, count=self.dummy_i32, items=self._dummy_2d, capacity=0,
                head=self.dummy_i32, next_of=self.dummy_i32, inv_cell=S(1.0), mask=self._dummy_dims,
                x_built=self._dummy_vec3, half_skin=S(0.0))),
            "rec": fill(structs.pairs, pairs=self.pairs, count=self.pair_count),
            "hist": self.history.kernel_args(structs.history, update),
        }

    def _slot_args(self, struct_type):
        g = self.grid if isinstance(self.grid, SlotsGrid) else None
        model = self.model
        if g is None:
            return fill(struct_type, count=self.dummy_i32, items=self.dummy_i32,
                        lower=model.vec3(0.0, 0.0, 0.0), inv_cell=model.scalar(1.0),
                        dims=wp.vec3i(1, 1, 1), per_cell=1)
        return fill(struct_type, count=g.count, items=g.items, lower=g.lower_vec, inv_cell=g.inv_cell,
                    dims=g.dims_vec, per_cell=g.slots_per_cell)

    # ---- cell order ---------------------------------------------------------------------------
    def reorder(self, state: State, scratch: State):
        """Put the loose particles' state (and their constants) in the grid's cell order, in
        place: through ``scratch``, then back, so the current buffer stays the current one and
        the graphs recorded for it still serve (a swap would have the next calls run plainly and
        record again). The list is rebuilt next."""
        self.neighbours.fit(state.x, self.model.n_all)  # the table to where the particles are now
        self.cell_order.apply(self.neighbours.grid, state, scratch,
                              self.model.constants.arrays + self.model.constants.int_arrays)
        renamed = self.cell_order.new_of_old
        self.neighbours.permute(self.cell_order.order, renamed, self.model.count)
        if self.history.total:
            self.history.permute(self.cell_order.order, renamed, self.model.count)
        for name in ("x", "v", "w", "q", "ncontact"):
            wp.copy(getattr(state, name), getattr(scratch, name))
        state.stale.fill_(1)

    def slot_ids(self) -> np.ndarray | None:
        """Which loose particle each storage slot holds; None while in particle order."""
        if self.cell_order is None or not self.cell_order.permuted:
            return None
        return self.cell_order.ids.numpy()

    def open_contacts(self) -> dict:
        """The contacts holding history: {(particle, partner): (tangential spring, rolling
        moment or None)} with particles by index (loose first, then the bodies' spheres) and the
        partner a particle index, ("plane", p) or ("collider", c)."""
        model = self.model
        ids = self.slot_ids()
        to_id = (np.arange(model.n_all) if ids is None
                 else np.concatenate([ids, np.arange(model.count, model.n_all)]))
        out = {}
        items = self.neighbours.items.numpy() if self.history.entries else None
        for (slot, key), springs in self.history.open_contacts(items).items():
            if key >= 0:
                partner = int(to_id[key])
            elif key >= -1 - model.num_planes:
                partner = ("plane", -2 - key)
            else:
                partner = ("collider", -2 - model.num_planes - key)
            out[(int(to_id[slot]), partner)] = springs
        return out

    # ---- test hook ----------------------------------------------------------------------------
    def contact_pairs(self, src: State, dt: float) -> set[tuple[int, int]]:
        """Every particle pair (i < j) the neighbour pass finds in contact in ``src``, as seen
        from i (indices: loose particles first, then the bodies' spheres)."""
        model = self.model
        if not model.has_pairs:
            return set()
        if self.pairs.shape[0] < PAIR_CAPACITY:
            self.pairs = wp.zeros(PAIR_CAPACITY, dtype=wp.vec2i, device=model.device)
        self.pair_count.zero_()
        scratch = State(model.n_all, model.precision, model.device)
        self.eval_step(self.variant(record_pairs=True), src, scratch, dt, cache=False, update=False)
        src.stale.zero_()  # the list (if any) is now built for these positions
        if model.bodies is not None:
            model.bodies.clear_loads()
        k = int(self.pair_count.numpy()[0])
        if k > PAIR_CAPACITY:
            raise RuntimeError(f"{k} pairs exceed the test hook's capacity {PAIR_CAPACITY}")
        found = self.pairs.numpy()[:k].astype(np.int64)
        ids = self.slot_ids()
        if ids is not None:
            found = np.concatenate([ids, np.arange(model.count, model.n_all)])[found]
        seen = {tuple(map(int, p)) for p in found}
        one_sided = sorted(p for p in seen if p[::-1] not in seen)
        if one_sided and not isinstance(self.grid, SlotsGrid):  # the slots grid drops by design
            raise RuntimeError(f"contacts seen from one side only (i sees j, j not i): {one_sided[:5]}")
        return {p for p in seen if p[0] < p[1]}
