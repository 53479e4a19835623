"""The classic-control environments' facts by compiled-physics id, torch-free.

The compiled physics (``kernels/physics.py``) and the fused engine key their tables on these ids; each env
class names its id (``PHYSICS_ID``), so the torch path finds the compiled twin of an env without the kernels
importing the envs.

>>> STATE_DIM[MC3D], N_ACTIONS[MC3D], EPISODE_CAP[MC3D], PARAMS[CART_POLE].__name__
(4, 5, 4000, 'CartPoleParams')
"""
from __future__ import annotations

from pts_torchrl.facts import cart_pole, mountain_car, mountain_car_3d

MC2D, MC3D, CART_POLE = 0, 1, 2

_FACTS = {MC2D: mountain_car, MC3D: mountain_car_3d, CART_POLE: cart_pole}
TITLES: dict[int, str] = {MC2D: "Mountain Car 2D", MC3D: "Mountain Car 3D", CART_POLE: "Cart Pole"}
PARAMS: dict[int, type] = {MC2D: mountain_car.MountainCarParams, MC3D: mountain_car_3d.MountainCar3DParams,
                           CART_POLE: cart_pole.CartPoleParams}
STATE_DIM: dict[int, int] = {env: facts.OBSERVATION_DIMS for env, facts in _FACTS.items()}
N_ACTIONS: dict[int, int] = {env: facts.N_ACTIONS for env, facts in _FACTS.items()}
EPISODE_CAP: dict[int, int] = {env: facts.EPISODE_CAP for env, facts in _FACTS.items()}
