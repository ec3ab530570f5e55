"""The SPH interaction pass: continuity, pressure, viscosity and density diffusion per particle.

Each particle gathers its own sums over neighbours (no write conflicts, deterministic).
The kernel is specialised at build time (``wp.static``) for periodicity, cell reach and
the model choices, so unused terms cost nothing.
"""
import warp as wp

from .cells import Grid, cell_coord, cell_fraction, row_range, separation
from .constants import FLUID, PINNED, WALL, SphConstants
from .laws import (KernelConstants, artificial_viscosity_acceleration, continuity_rate, continuity_rate_volume,
                   corrected_gradient, diffusion_fourtakas, diffusion_molteni, gradient_moment,
                   kernel_gradient_factor, laminar_viscosity_acceleration, monaghan_mu, pressure_acceleration,
                   shepard_share,
                   pressure_acceleration_difference, pressure_acceleration_volume)

wp.set_module_options({"enable_backward": False})

_CACHE = {}


def interaction_kernel(periodic: bool, reach: int, diffusion: str, artificial: bool, laminar: bool,
                       porous: bool = False, porous_pressure: str = "volume", own_mass: bool = False,
                       pinned_from_fluid_only: bool = False, pinned_gradient: bool = False,
                       pinned_relative: bool = False):
    """The interaction kernel for one combination of options (built once, then cached).

    ``porous``: the density carried is the superficial eps rho (volume-averaged SPH); the
    pressure acceleration is scaled by the particle's porosity eps_a and also added, unscaled,
    to ``acc_pressure_sum`` (restarted when ``restart`` is set; the coupler hands the remaining
    (1 - eps_a) share to the DEM spheres), and density diffusion acts on the intrinsic density
    rho = (eps rho)/eps, the neighbours' from ``inv_eps`` = 1/eps. ``porous_pressure`` ([coupling]
    key): "volume" takes the pressure term and continuity in the volume-weighted forms
    (:func:`laws.pressure_acceleration_volume`), "density" in those of the plain pass.
    ``own_mass``: each neighbour's mass is read from ``mass`` (kg, one per particle) instead of the
    fluid's ``c.mass``: the pinned particles of the impermeable model carry the volume of bed they
    stand for (``geometry.pinned_volumes``). Without it ``mass`` is never read.
    ``pinned_from_fluid_only`` ([coupling].pinned_force_from = "fluid"): a pinned particle's pressure and
    viscous acceleration sums its fluid neighbours only; walls and other spheres reach its sphere through
    the DEM's contacts instead (its continuity still sums every neighbour, and fluid particles are pushed
    by pinned ones as before).
    ``pinned_gradient`` ([coupling].pinned_pressure = "gradient"): a pinned particle's pressure
    acceleration is :func:`laws.pressure_acceleration_difference`, -(1/rho_a) sum V_b (p_b - p_a) grad W,
    times the inverse of its kernel's moment matrix (:func:`laws.corrected_gradient`), so its sphere gets
    -V grad p, exact for a linearly varying pressure, and not the absolute pressure times the truncation
    of its kernel sum (fluid particles keep their form).
    ``pinned_relative`` ([coupling].pinned_pressure = "relative"): a pinned particle's pressure
    acceleration is the fluid's form with the pressure taken relative to the kernel-weighted mean
    pressure of its neighbours, p_ref = sum V_b p_b W / sum V_b W (:func:`laws.shepard_share`):
    a uniform pressure then gives nothing, however the neighbours are laid out, while the particle's
    own pressure still pushes it out of a compression as in the symmetric form.
    """
    key = (periodic, reach, diffusion, artificial, laminar, porous, porous and porous_pressure == "volume",
           own_mass, pinned_from_fluid_only, pinned_gradient, pinned_relative)
    if key not in _CACHE:
        _CACHE[key] = _build(*key)
    return _CACHE[key]


def _build(periodic: bool, reach: int, diffusion: str, artificial: bool, laminar: bool, porous: bool,
           volume: bool, own_mass: bool, pinned_from_fluid_only: bool, pinned_gradient: bool,
           pinned_relative: bool):
    molteni = diffusion == "molteni"
    fourtakas = diffusion == "fourtakas"

    @wp.kernel(module="unique", enable_backward=False)
    def interact(xr: wp.array(dtype=wp.vec4), vp: wp.array(dtype=wp.vec4), kind: wp.array(dtype=wp.int32),
                 offsets: wp.array(dtype=wp.int32), g: Grid, k: KernelConstants, c: SphConstants,
                 ext: wp.array(dtype=wp.vec3), eps: wp.array(dtype=float), inv_eps: wp.array(dtype=float),
                 stats: wp.array(dtype=float), want_stats: int, restart: int,
                 acc: wp.array(dtype=wp.vec3), drho: wp.array(dtype=float),
                 acc_pressure_sum: wp.array(dtype=wp.vec3), mass: wp.array(dtype=float)):
        # xr = (x, y, z, rho), rho < 0 marking a particle that is not fluid; vp = (vx, vy, vz, p/rho^2)
        i = wp.tid()
        a4 = xr[i]
        xa = wp.vec3(a4[0], a4[1], a4[2])
        rho_a = wp.abs(a4[3])
        u4 = vp[i]
        va = wp.vec3(u4[0], u4[1], u4[2])
        P_a = u4[3]
        ka = kind[i]
        m_fluid = c.mass
        acc_a = wp.vec3(0.0, 0.0, 0.0)
        acc_p = wp.vec3(0.0, 0.0, 0.0)
        drho_a = float(0.0)
        eps_a = float(1.0)
        ri_a = rho_a  # the intrinsic density, which the density diffusion acts on
        if wp.static(porous):
            eps_a = eps[i]
            ri_a = rho_a / eps_a
        inv_rho_a = 1.0 / rho_a  # the volume form's 1/rho_a and p_a/rho_a
        Q_a = P_a * rho_a
        mu_max = float(0.0)
        moment = wp.mat33(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # sum V_b (x_b - x_a) (x) grad W (pinned)
        # relative form (pinned): the pressure term per pascal of a uniform pressure, and the sums
        # sum V_b p_b W, sum V_b W of the neighbours' mean pressure
        acc_unit = wp.vec3(0.0, 0.0, 0.0)
        p_sum = float(0.0)
        w_sum = float(0.0)
        cc = cell_coord(g, xa)
        f = cell_fraction(g, xa, cc)
        for dz in range(-wp.static(reach), wp.static(reach) + 1):
            for dy in range(-wp.static(reach), wp.static(reach) + 1):
                for piece in range(wp.static(2 if periodic else 1)):
                    rng = row_range(g, offsets, cc, f, dy, dz, wp.static(reach), piece, k.h2)
                    for j in range(rng[0], rng[1]):
                        b4 = xr[j]
                        xb = wp.vec3(b4[0], b4[1], b4[2])
                        d = xa - xb
                        if wp.static(periodic):
                            d = separation(g, xa, xb)
                        r2 = wp.dot(d, d)
                        if r2 < k.h2 and j != i:
                            rho_b = wp.abs(b4[3])
                            m = m_fluid
                            if wp.static(own_mass):
                                m = mass[j]
                            w4 = vp[j]
                            vab = va - wp.vec3(w4[0], w4[1], w4[2])
                            r = wp.sqrt(r2)
                            F = kernel_gradient_factor(k, r)
                            vr = wp.dot(vab, d)
                            inv_rho_b = float(0.0)
                            if wp.static(volume):
                                inv_rho_b = 1.0 / rho_b  # also the diffusion's V_b: no more quotients per pair
                                drho_a += continuity_rate_volume(m, rho_a, inv_rho_b, F, vr)
                            else:
                                drho_a += continuity_rate(m, F, vr)
                            pushes = ka != WALL
                            if wp.static(pinned_from_fluid_only):
                                pushes = pushes and (ka != PINNED or b4[3] > 0.0)  # b4[3] > 0: b is fluid
                            if pushes:
                                if wp.static(pinned_gradient) and ka == PINNED:
                                    inv_b = 1.0 / rho_b  # one quotient for both sums
                                    acc_p += pressure_acceleration_difference(m, Q_a, w4[3] * rho_b, inv_rho_a,
                                                                              inv_b, F, d)
                                    moment += gradient_moment(m * inv_b, F, d)
                                elif wp.static(volume):
                                    acc_p += pressure_acceleration_volume(m, Q_a, w4[3] * rho_b, inv_rho_a,
                                                                          inv_rho_b, F, d)
                                else:
                                    acc_p += pressure_acceleration(m, P_a, w4[3], F, d)
                                if wp.static(pinned_relative):
                                    if ka == PINNED:
                                        share = shepard_share(m / rho_b, w4[3] * rho_b * rho_b, k, r)
                                        p_sum += share[0]
                                        w_sum += share[1]
                                        if wp.static(volume):
                                            acc_unit += pressure_acceleration_volume(m, inv_rho_a, inv_rho_b,
                                                                                     inv_rho_a, inv_rho_b, F, d)
                                        else:
                                            acc_unit += pressure_acceleration(m, inv_rho_a * inv_rho_a,
                                                                              1.0 / (rho_b * rho_b), F, d)
                                if wp.static(laminar):
                                    acc_a += laminar_viscosity_acceleration(m, c.nu, rho_a, rho_b, F, r2, c.eta2, vab)
                                mu = monaghan_mu(c.hs, vr, r2, c.eta2)
                                mu_max = wp.max(mu_max, -mu)
                                if wp.static(artificial):
                                    acc_a += artificial_viscosity_acceleration(m, c.alpha, c.c0, rho_a, rho_b, mu, F, d)
                                if wp.static(molteni or fourtakas):
                                    if ka == FLUID and b4[3] > 0.0:
                                        ri_b = rho_b
                                        if wp.static(porous):
                                            ri_b = rho_b * inv_eps[j]  # a product per pair, not a quotient
                                        V_b = m / rho_b
                                        if wp.static(volume):
                                            V_b = m * inv_rho_b
                                        if wp.static(molteni):
                                            drho_a += eps_a * diffusion_molteni(c.delta_hs_c0, V_b, ri_a, ri_b, F)
                                        if wp.static(fourtakas):
                                            drho_a += eps_a * diffusion_fourtakas(c.delta_hs_c0, V_b, ri_a, ri_b,
                                                                                  F, c.rho0, c.gamma, c.inv_c0_2,
                                                                                  c.gravity, d)
        if wp.static(pinned_gradient):
            if ka == PINNED:
                acc_p = corrected_gradient(moment, acc_p)
        if wp.static(pinned_relative):
            if ka == PINNED and w_sum > 0.0:
                acc_p -= (p_sum / w_sum) * acc_unit
        acc_a += eps_a * acc_p
        if wp.static(porous):
            if restart != 0:
                acc_pressure_sum[i] = acc_p
            else:
                acc_pressure_sum[i] = acc_pressure_sum[i] + acc_p
        if ka == FLUID:
            acc_a += c.gravity + ext[i]
            if want_stats != 0:
                a2 = wp.dot(acc_a, acc_a)
                # read first: after a few threads raise the maxima most skip the atomic
                if a2 > stats[0]:
                    wp.atomic_max(stats, 0, a2)
                if mu_max > stats[1]:
                    wp.atomic_max(stats, 1, mu_max)
        acc[i] = acc_a
        drho[i] = drho_a

    return interact
