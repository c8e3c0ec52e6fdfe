r"""A straddle-monorail car crossing simply supported girders: a vertical-plane model written
for the tests, independent of pcsim (numpy/scipy only; parameter values are passed in).

Bodies (rigid, moving at the constant speed V; their x is prescribed): car body and two
bogies, each with bounce z (up) and pitch th (about +y: a point at (dx, dz) from the centre
of mass moves by dz th along x and by -dx th along z). The collector is lumped into the front
bogie (its mechanism plane is horizontal, so it moves with the bogie in this plane).

Per bogie:
- air springs (vertical k_v, c_v; longitudinal k_h, c_h) and a traction link (longitudinal
  k_t, c_t) between car body and bogie at given heights, the air springs at the bogie's x;
- running tires (per axle: the two tires together, 2 K_z, 2 C_z) on the girders' vertical
  deflection w(x, t) under the wheel: F = K_z d + C_z d', d = w(x_w) - z_wheel (+ const),
  d' = w_t + V w_x - z_wheel'; the force is normal to the deflected surface, so its
  horizontal part -F_0 w_x (F_0 the static load) pitches the bogie about its centre above;
- guide and stabilizing tires pressed on the beam's faces: in this plane their only effect is
  the cornering force of the vertical slip, F = -K_alpha alpha with the slip angle
  alpha = (v_z - w_t) / V + th_b: the contact's vertical velocity relative to the face (which
  moves with the girder, w_t at the contact) and the bogie's pitch, which tilts the wheel's
  vertical spin axis and so its heading.

Girders: spans [k L, (k + 1) L] on rigid bearings, w = sum_n q_n sin(n pi (x - k L) / L),
modal mass m L / 2, stiffness (n pi / L)^4 EI L / 2, damping alpha M + beta K (Rayleigh).

The equations are linear with coefficients that change as the wheels move: integrated by the
trapezoidal rule with steps that end where a wheel crosses a joint (the slope under it jumps
there), from the static equilibrium at rest at t = 0 (no rolling resistance, no slip).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

G = 9.81


@dataclass
class CarOnGirders:
    speed: float                  # m/s
    x_car0: float                 # car-body centre x at t = 0
    m_car: float
    I_car: float                  # pitch inertia about the centre of mass
    z_car: float                  # height of the car body's centre of mass
    m_bogie: float                # per bogie, front bogie plus the collector's `m_extra`
    I_bogie: float
    z_bogie: float
    bogie_distance: float
    axle_distance: float
    guide_distance: float
    wheel_z: float                # running-wheel centre height
    K_z: float                    # one running tire
    C_z: float
    c_guide: float                # K_alpha / V of one guide tire
    c_stab: float                 # K_alpha / V of one stabilizing tire
    k_air_v: float                # per bogie (both air springs)
    c_air_v: float
    k_air_h: float
    c_air_h: float
    z_air: float
    k_trac: float
    c_trac: float
    z_trac: float
    L: float                      # girder span
    girders: range                # girder indices k
    EI: float
    m_girder: float               # kg/m
    alpha: float
    beta: float
    n_modes: int = 12
    extra: tuple = ()             # (mass, dx, dz, I_yy) lumped on the front bogie
    rolling: tuple = ((), ())     # per bogie: (rolling-resistance force, height) of its tires
    tire_load: tuple = (0.0, 0.0)  # per bogie: static normal force of one running tire

    # --------------------------------------------------------------- layout
    def _nb(self) -> int:
        return 6

    def _ng(self) -> int:
        return len(self.girders) * self.n_modes

    def bogie_x0(self, b: int) -> float:
        return self.x_car0 + (0.5 if b == 0 else -0.5) * self.bogie_distance

    def mass(self) -> np.ndarray:
        n = self._nb() + self._ng()
        M = np.zeros((n, n))
        M[0, 0], M[1, 1] = self.m_car, self.I_car
        for b in (0, 1):
            i = 2 + 2 * b
            M[i, i], M[i + 1, i + 1] = self.m_bogie, self.I_bogie
        for m, dx, dz, I in self.extra:  # lumped on the front bogie (indices 2, 3)
            B = np.array([1.0, -dx])
            M[2:4, 2:4] += m * np.outer(B, B)
            M[3, 3] += m * dz * dz + I
        mg = self.m_girder * self.L / 2
        for j in range(self._ng()):
            M[6 + j, 6 + j] = mg
        return M

    def _girder_K(self) -> np.ndarray:
        n = np.arange(1, self.n_modes + 1)
        k = (n * np.pi / self.L) ** 4 * self.EI * self.L / 2
        return np.tile(k, len(self.girders))

    def _shape(self, x: float, x_ref: float):
        """(index slice, phi, dphi/dx) at x on the girder holding x_ref, or None."""
        kk = int(np.floor(x_ref / self.L))
        if kk not in self.girders:
            return None
        g = self.girders.index(kk)
        xi = min(max((x - kk * self.L) / self.L, 0.0), 1.0)
        n = np.arange(1, self.n_modes + 1)
        sl = slice(6 + g * self.n_modes, 6 + (g + 1) * self.n_modes)
        return sl, np.sin(n * np.pi * xi), n * np.pi / self.L * np.cos(n * np.pi * xi)

    def _constant(self):
        """K, C, F of the bodies' suspension, the girders and gravity (time-independent)."""
        if getattr(self, "_const", None) is not None:
            return self._const
        n = self._nb() + self._ng()
        K, C, F = np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)
        F[0] = -self.m_car * G
        F[2] = F[4] = -self.m_bogie * G
        for m, dx, dz, I in self.extra:
            F[2] += -m * G
            F[3] += m * G * dx  # moment of the weight about +y
        gK = self._girder_K()
        gM = self.m_girder * self.L / 2
        for j in range(self._ng()):
            K[6 + j, 6 + j] += gK[j]
            C[6 + j, 6 + j] += self.alpha * gM + self.beta * gK[j]
        for b in (0, 1):
            ib = 2 + 2 * b
            xb_rel = (0.5 if b == 0 else -0.5) * self.bogie_distance  # bogie x from car centre
            # air springs (vertical) at the bogie's x
            v = np.zeros(n)
            v[0], v[1], v[ib] = 1.0, -xb_rel, -1.0
            K += self.k_air_v * np.outer(v, v)
            C += self.c_air_v * np.outer(v, v)
            # longitudinal: the air springs' shear and the traction link
            for k, c, z in ((self.k_air_h, self.c_air_h, self.z_air),
                            (self.k_trac, self.c_trac, self.z_trac)):
                v = np.zeros(n)
                v[1], v[ib + 1] = z - self.z_car, -(z - self.z_bogie)
                K += k * np.outer(v, v)
                C += c * np.outer(v, v)
        self._const = (K, C, F)
        return self._const

    def matrices(self, t: float, t_ref: float | None = None, moving: bool = True):
        """K, C and the load vector F (gravity; and, moving, the rolling resistance's
        moments) at time t; each wheel on the girder it is on at t_ref (default t)."""
        t_ref = t if t_ref is None else t_ref
        K0, C0, F0 = self._constant()
        K, C, F = K0.copy(), C0.copy(), F0.copy()
        for b in (0, 1):
            ib = 2 + 2 * b
            xb = self.bogie_x0(b) + self.speed * t
            xr = self.bogie_x0(b) + self.speed * t_ref
            if moving:  # rolling resistance (static tire loads) against the travel
                for fx, z in self.rolling[b]:
                    F[ib + 1] += -fx * (z - self.z_bogie)
            for dx in (self.axle_distance / 2, -self.axle_distance / 2):
                # the axle's two tires: d = w(x) - (z_b - dx th_b) (+ const)
                sh = self._shape(xb + dx, xr + dx)
                if sh is None:
                    idx, v = np.array([ib, ib + 1]), np.array([-1.0, dx])
                    K[np.ix_(idx, idx)] += 2 * self.K_z * np.outer(v, v)
                    C[np.ix_(idx, idx)] += 2 * self.C_z * np.outer(v, v)
                    continue
                sl, phi, dphi = sh
                idx = np.r_[ib, ib + 1, np.arange(sl.start, sl.stop)]
                v = np.r_[-1.0, dx, phi]
                vx = np.r_[0.0, 0.0, dphi]
                blk = np.ix_(idx, idx)
                K[blk] += 2 * self.K_z * np.outer(v, v)
                C[blk] += 2 * self.C_z * np.outer(v, v)
                # d' holds the convective rate V w_x: a stiffness 2 C_z V (v vx^T)
                K[blk] += 2 * self.C_z * self.speed * np.outer(v, vx)
                if moving:
                    # the force follows the surface's normal (-w_x, 1): its horizontal part
                    # -F w_x at the contact (z_bogie below the centre) pitches the bogie
                    e = np.zeros(idx.size)
                    e[1] = 1.0
                    K[blk] += -2 * self.tire_load[b] * (-self.z_bogie) * np.outer(e, vx)
            # guide (4: 2 per x) and stabilizing (2 at x = 0) tires: vertical slip
            for dx, c in ((self.guide_distance / 2, 2 * self.c_guide),
                          (-self.guide_distance / 2, 2 * self.c_guide), (0.0, 2 * self.c_stab)):
                sh = self._shape(xb + dx, xr + dx)
                if sh is None:
                    idx, v = np.array([ib, ib + 1]), np.array([1.0, -dx])
                else:
                    idx = np.r_[ib, ib + 1, np.arange(sh[0].start, sh[0].stop)]
                    v = np.r_[1.0, -dx, -sh[1]]
                blk = np.ix_(idx, idx)
                C[blk] += c * np.outer(v, v)
                if moving:  # the pitch tilts the vertical spin axis, so the heading, by th
                    e = np.zeros(idx.size)
                    e[1] = 1.0
                    K[blk] += c * self.speed * np.outer(v, e)
        return K, C, F

    def crossing_times(self, t_end: float) -> list[float]:
        """Times a running, guide or stabilizing wheel crosses a joint in (0, t_end)."""
        times = set()
        for b in (0, 1):
            for dx in (self.axle_distance / 2, -self.axle_distance / 2, self.guide_distance / 2,
                       -self.guide_distance / 2, 0.0):
                x0 = self.bogie_x0(b) + dx
                for k in list(self.girders) + [self.girders[-1] + 1]:
                    tc = (k * self.L - x0) / self.speed
                    if 0 < tc < t_end:
                        times.add(tc)
        return sorted(times)

    def static_state(self) -> np.ndarray:
        """At rest (no rolling resistance), as pcsim's start state."""
        K, _, F = self.matrices(0.0, moving=False)
        return np.linalg.solve(K, F)

    def run(self, t_out: np.ndarray, dt: float = 2e-4):
        """Displacements q(t) and accelerations q''(t) at t_out (uniform, from t = 0) from the
        static state: the trapezoidal rule on the first-order form (second order, A-stable),
        steps of at most dt that end on every output time and every joint crossing."""
        Mm = self.mass()
        Minv = np.linalg.inv(Mm)
        n = Mm.shape[0]
        y = np.concatenate([self.static_state(), np.zeros(n)])
        t_end = float(t_out[-1])
        cross = self.crossing_times(t_end)
        grid = [0.0]
        for a, b in zip(t_out[:-1], t_out[1:]):
            marks = [a] + [c for c in cross if a < c < b] + [b]
            for u, w in zip(marks[:-1], marks[1:]):
                m = max(1, int(np.ceil((w - u) / dt - 1e-9)))
                grid += list(u + (w - u) * np.arange(1, m + 1) / m)
        grid = np.array(grid)

        def system(t, t_ref):
            K, C, F = self.matrices(t, t_ref=t_ref)
            A = np.zeros((2 * n, 2 * n))
            A[:n, n:] = np.eye(n)
            A[n:, :n], A[n:, n:] = -Minv @ K, -Minv @ C
            return A, np.concatenate([np.zeros(n), Minv @ F])

        Q, Acc = np.zeros((t_out.size, n)), np.zeros((t_out.size, n))
        k_out = {round(float(t) * 1e9): i for i, t in enumerate(t_out)}

        def store(t, y, A, b):
            i = k_out.get(round(float(t) * 1e9))
            if i is not None:
                Q[i], Acc[i] = y[:n], (A @ y + b)[n:]

        A1, b1 = system(0.0, 0.5 * grid[1])
        store(0.0, y, A1, b1)
        I2 = np.eye(2 * n)
        crossing = {round(c * 1e9) for c in cross}
        for t0, t1 in zip(grid[:-1], grid[1:]):
            mid = 0.5 * (t0 + t1)  # no wheel crosses a joint inside (t0, t1)
            if round(t0 * 1e9) in crossing:  # a wheel moved onto the next girder at t0
                A0, b0 = system(t0, mid)
            else:
                A0, b0 = A1, b1
            A1, b1 = system(t1, mid)
            h = t1 - t0
            y = np.linalg.solve(I2 - 0.5 * h * A1, (I2 + 0.5 * h * A0) @ y + 0.5 * h * (b0 + b1))
            store(t1, y, A1, b1)
        return Q, Acc

    def midspan(self, Q: np.ndarray, k: int) -> np.ndarray:
        g = self.girders.index(k)
        n = np.arange(1, self.n_modes + 1)
        return Q[:, 6 + g * self.n_modes: 6 + (g + 1) * self.n_modes] @ np.sin(n * np.pi / 2)
