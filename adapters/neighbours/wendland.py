"""The Wendland C2 kernel that weighs neighbours, as Warp functions (SI units).

One kernel for the SPH passes (support h) and the coupling's averages (support hc):
W(r) = 21/(2 pi h^3) (1 - q)^4 (4q + 1), q = r/h <= 1, and grad_a W(r_ab) = F(r) r_ab.
"""
import math

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.struct
class KernelConstants:
    """Wendland C2 constants for support h (m): hoisted out of the pair loops."""

    h: float  #: support, m
    h2: float  #: h^2, m^2
    inv_h: float  #: 1/h, 1/m
    w_norm: float  #: 21/(2 pi h^3), 1/m^3
    grad_norm: float  #: -210/(pi h^5), 1/m^5


def kernel_constants(h: float) -> KernelConstants:
    """The constants of the kernel of support ``h`` (m)."""
    k = KernelConstants()
    k.h = h
    k.h2 = h * h
    k.inv_h = 1.0 / h
    k.w_norm = 21.0 / (2.0 * math.pi * h**3)
    k.grad_norm = -210.0 / (math.pi * h**5)
    return k


@wp.func
def wendland(k: KernelConstants, q: float):
    """W (1/m^3) at q = r/h, 0 <= q < 1: 21/(2 pi h^3) (1-q)^4 (4q+1)."""
    a = 1.0 - q
    a2 = a * a
    return k.w_norm * a2 * a2 * (4.0 * q + 1.0)


@wp.func
def kernel_value(k: KernelConstants, r: float):
    """W (1/m^3) at distance r (m); 0 for r >= h."""
    q = r * k.inv_h
    if q >= 1.0:
        return 0.0
    return wendland(k, q)


@wp.func
def kernel_value_r2(k: KernelConstants, r2: float):
    """W (1/m^3) at squared distance r2 (m^2); 0 for r2 >= h^2 (no square root beyond the support)."""
    if r2 >= k.h2:
        return 0.0
    return wendland(k, wp.sqrt(r2) * k.inv_h)


@wp.func
def kernel_gradient_factor(k: KernelConstants, r: float):
    """F(r) with grad_a W(r_ab) = F r_ab: F = -210/(pi h^5) (1-q)^3 (1/m^5), 0 for q >= 1."""
    q = r * k.inv_h
    if q >= 1.0:
        return 0.0
    a = 1.0 - q
    return k.grad_norm * a * a * a
