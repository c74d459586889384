"""The robot's people sensor: field of view, occlusion, missed and false detections, latency.

:class:`Sensor` turns the true positions of the people into what a detector on the robot
reports, per :class:`~interpnav.config.SensorConfig`:

* **Field of view and range.** A person's disc of radius ``humans.radius_m`` spans an angle
  ``2 asin(r / d)`` seen from the sensor (at the robot's centre). ``N_RAYS`` rays sample that
  span; a ray counts when it lies within the field of view (centred on the robot's heading)
  and, with occlusion on, reaches the person's disc before any wall of the map and before any
  other person's disc. A person is *detectable* when the distance to their centre is within
  ``[min_range_m, max_range_m]`` and the counted share of rays is at least
  ``min_visible_fraction``. The angular share, rather than one segment to the centre, lets a
  person half behind a corner be seen and one whose centre peeks past another's shoulder be
  missed, as with a detector that needs enough of a body.
* **Detection.** A detectable person is detected with a probability falling linearly with
  range between ``detection_falloff_m``; the detection is the true centre plus isotropic
  Gaussian noise of ``noise_sigma_m``.
* **False positives.** Their count in a step is Poisson with mean ``false_positives_per_s *
  dt``, each placed uniformly (by area) in the field of view's sector between the two ranges;
  those inside a wall, behind one or behind a person are dropped (a detector does not fire on
  space it does not see), so that the survivors are uniform in the visible area.
* **Latency.** A measurement taken at t is delivered at the first step whose time is at or
  after ``t + latency_s`` (within 1e-9 s), stamped t.
* **Scan.** Beside its detections every measurement of a sensor that is not ideal carries a
  :class:`~interpnav.types.Scan`: one ray every ``SCAN_STEP_DEG`` across the field of view,
  each ending at the first wall or person's body it meets (with occlusion on; every body,
  detected or not, as a scanner's beams stop at them) or at ``max_range_m``. It says what the
  robot sees free, for the planners that limit their speed by what it cannot see
  (:mod:`interpnav.planners.passive_safety`); it draws nothing.

Every random draw comes from the generator passed in, and how many are drawn in a step
depends on the configuration and the number of people of the scene only, never on what is
seen: noise for all people (present or not), a uniform per person for detection, a Poisson
count and two uniforms per false-positive candidate. Planners run on one seed therefore share
the same draws. With the ``ideal`` configuration the only draws are the noise, exactly those of
:class:`~interpnav.sim.tracker.Tracker` (same call, same shape), so that feeding its
measurements to a noise-free ``Tracker`` reproduces today's tracks bit for bit.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from interpnav.config import SensorConfig
from interpnav.geometry import Map
from interpnav.types import BoolArray, FloatArray, IntArray, InterpnavError, RobotState, Scan

__all__ = ["N_RAYS", "SCAN_STEP_DEG", "Sensor", "SensorFrame"]

#: Rays sampling a person's angular width (odd, so that one aims at the centre).
N_RAYS = 9
#: Angle between two rays of a scan, deg (1 deg: 0.17 m apart at a lidar's 10 m, under half
#: a person's width, so that no body falls between two rays within range).
SCAN_STEP_DEG = 1.0
#: Slack of the latency comparison, s: times are multiples of dt, computed, not accumulated.
_TIME_SLACK_S = 1e-9


@dataclass(frozen=True, eq=False)
class SensorFrame:
    """One measurement of the sensor, as delivered.

    Parameters
    ----------
    time_s : float
        When the measurement was taken (its stamp), s.
    delivered_s : float
        When it was delivered (``time_s`` plus the latency, rounded up to a step), s.
    measured : array of shape (H, 2)
        True positions plus noise of every person of the scene, m (meaningful where
        ``detected``; the ideal tracker reads all of it).
    detected : bool array of shape (H,)
        Who was detected.
    visible_fraction : array of shape (H,)
        Share of each person's angular width in view and unoccluded, in [0, 1] (0 when
        absent or out of range).
    false_positives : array of shape (k, 2)
        Positions of the false detections, m.
    scan : Scan or None
        What the sensor saw free when it took the measurement; None for the ideal sensor.
    """

    time_s: float
    delivered_s: float
    measured: FloatArray
    detected: BoolArray
    visible_fraction: FloatArray
    false_positives: FloatArray
    scan: Scan | None = None

    def detections(self) -> tuple[FloatArray, IntArray]:
        """What a tracker may use: positions (n, 2), m, and, for scoring only, their sources.

        Returns
        -------
        positions : array of shape (n, 2)
            The detected people's measured positions (in person order), then the false
            positives, m.
        sources : int array of shape (n,)
            Index of the person each detection comes from, -1 for a false positive (the
            truth: for metrics, never for the tracker).
        """
        people = self.detected.nonzero()[0]
        positions = np.concatenate([self.measured[people], self.false_positives])
        sources = np.concatenate(
            [people.astype(np.int64), np.full(len(self.false_positives), -1, dtype=np.int64)]
        )
        return positions, sources


def _ray_disc_entry(
    origin_offset: FloatArray, unit: FloatArray, radius_m: float
) -> tuple[FloatArray, BoolArray]:
    """Distance along unit rays to where they enter discs, and whether they do.

    ``origin_offset`` (..., 2) is each disc's centre minus the ray's origin, ``unit`` (..., 2)
    the ray's direction (broadcast against each other).
    """
    along = origin_offset[..., 0] * unit[..., 0] + origin_offset[..., 1] * unit[..., 1]
    across2 = (
        origin_offset[..., 0] ** 2 + origin_offset[..., 1] ** 2 - along * along
    )  # squared distance of the centre from the ray's line
    half_chord2 = radius_m * radius_m - across2
    hits = (half_chord2 >= 0.0) & (along > 0.0)
    entry = along - np.sqrt(np.maximum(half_chord2, 0.0))
    return np.asarray(entry, dtype=np.float64), np.asarray(hits, dtype=np.bool_)


class Sensor:
    """A people detector on the robot.

    Parameters
    ----------
    config : SensorConfig
        What it sees.
    n_humans : int
        People of the scene (the noise is drawn for all of them at every step).
    dt_s : float
        Time between two measurements (the world's step), s.
    human_radius_m : float
        Radius of a person's disc, for occlusion and angular width, m.
    obstacles : Map or None
        Walls that hide people when ``config.occlusion``; ``None``: none.

    Examples
    --------
    >>> from interpnav.config import sensor_profile
    >>> from interpnav.types import RobotState
    >>> sensor = Sensor(sensor_profile("rgbd", latency_s=0.0), n_humans=2, dt_s=0.1,
    ...                 human_radius_m=0.35)
    >>> robot = RobotState(position=(0.0, 0.0), heading=0.0, velocity=(0.0, 0.0))
    >>> people = np.array([[2.0, 0.0], [-2.0, 0.0]])  # ahead and behind
    >>> (frame,) = sensor.measure(0.0, robot, people, np.array([True, True]),
    ...                           np.random.default_rng(3))
    >>> frame.visible_fraction.tolist()
    [1.0, 0.0]
    """

    def __init__(
        self,
        config: SensorConfig,
        *,
        n_humans: int,
        dt_s: float,
        human_radius_m: float,
        obstacles: Map | None = None,
    ) -> None:
        if n_humans < 0:
            raise InterpnavError(f"n_humans must be >= 0, got {n_humans}")
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise InterpnavError(f"dt_s must be positive, got {dt_s}")
        if not (math.isfinite(human_radius_m) and human_radius_m > 0.0):
            raise InterpnavError(f"human_radius_m must be positive, got {human_radius_m}")
        self.config = config
        self.n_humans = n_humans
        self.dt_s = float(dt_s)
        self.human_radius_m = float(human_radius_m)
        self.obstacles = Map() if obstacles is None else obstacles
        self._pending: deque[SensorFrame] = deque()
        #: The measurement taken at the last step, delivered or not (who is detected *now*).
        self.last_taken: SensorFrame | None = None
        # Fixed per configuration, so that the draws never depend on the scene's geometry.
        far = config.detection_probability_far
        self._draws_detection = config.detection_probability < 1.0 or (
            far is not None and far < 1.0
        )
        n_rays = max(1, math.ceil(config.fov_deg / SCAN_STEP_DEG - 1e-9))
        #: Ray directions of a scan relative to the heading, rad (the sectors' middles).
        self._scan_offsets = math.radians(config.fov_deg) * (
            (np.arange(n_rays, dtype=np.float64) + 0.5) / n_rays - 0.5
        )

    def reset(self) -> None:
        """Forget the measurements not yet delivered."""
        self._pending.clear()
        self.last_taken = None

    # ------------------------------------------------------------------ geometry

    def visible_fraction(
        self, origin: FloatArray, heading_rad: float, position: FloatArray, present: BoolArray
    ) -> FloatArray:
        """Share of each person's angular width in view and unoccluded, shape (H,).

        Parameters
        ----------
        origin : array of shape (2,)
            The sensor's position, m.
        heading_rad : float
            The centre of the field of view, rad.
        position : array of shape (H, 2)
            The people's centres, m.
        present : bool array of shape (H,)
            Who is in the scene (the absent neither count nor hide anyone).

        Returns
        -------
        array of shape (H,)
            In [0, 1]; 0 for the absent and those whose centre is outside the range.
        """
        config = self.config
        r = self.human_radius_m
        offset = np.asarray(position, dtype=np.float64) - origin
        distance = np.hypot(offset[:, 0], offset[:, 1])
        in_range = present & (distance >= config.min_range_m) & (distance <= config.max_range_m)
        fraction = np.zeros(len(offset))
        if not in_range.any():
            return fraction
        if config.fov_deg >= 360.0 and not config.occlusion:
            fraction[in_range] = 1.0
            return fraction
        bearing = np.arctan2(offset[:, 1], offset[:, 0])
        half_width = np.arcsin(np.minimum(r / np.maximum(distance, 1e-12), 1.0))
        spread = np.linspace(-1.0, 1.0, N_RAYS)
        angle = bearing[:, None] + half_width[:, None] * spread  # (H, K)
        counted = np.broadcast_to(in_range[:, None], angle.shape).copy()
        if config.fov_deg < 360.0:
            off_axis = (angle - heading_rad + math.pi) % (2.0 * math.pi) - math.pi
            counted &= np.abs(off_axis) <= math.radians(config.fov_deg) / 2.0
        if config.occlusion:
            unit = np.stack([np.cos(angle), np.sin(angle)], axis=-1)  # (H, K, 2)
            # Where each ray meets its own person (the tangent rays at the disc's edge).
            own, _ = _ray_disc_entry(offset[:, None, :], unit, r)
            own = np.maximum(own, 0.0)
            # Every other present person's disc along every ray: (H, K, H).
            entry, hits = _ray_disc_entry(offset[None, None, :, :], unit[:, :, None, :], r)
            others = present[None, None, :] & ~np.eye(len(offset), dtype=np.bool_)[:, None, :]
            hidden: BoolArray = np.asarray((hits & others & (entry < own[..., None])).any(axis=-1))
            if not self.obstacles.is_empty:
                rows = in_range.nonzero()[0]
                walls = self.obstacles.ray_cast(
                    origin[None, :], angle[rows].reshape(1, -1), config.max_range_m
                ).distance_m.reshape(len(rows), N_RAYS)
                hidden[rows] |= walls < own[rows]
            counted &= ~hidden
        fraction[:] = counted.mean(axis=1)
        return fraction

    def scan(
        self,
        time_s: float,
        origin: FloatArray,
        heading_rad: float,
        position: FloatArray,
        present: BoolArray,
    ) -> Scan:
        """What the sensor sees free from ``origin``: the distance along each ray to the first
        wall or body, at most ``max_range_m`` (occlusion off: nothing stops a ray).

        Parameters
        ----------
        time_s : float
            The stamp, s.
        origin : array of shape (2,)
            The sensor's position, m.
        heading_rad : float
            The centre of the field of view, rad.
        position : array of shape (H, 2)
            The people's true centres, m (their bodies stop rays, detected or not).
        present : bool array of shape (H,)
            Who is in the scene.
        """
        config = self.config
        angles = heading_rad + self._scan_offsets
        ranges = np.full(angles.shape, float(config.max_range_m))
        if config.occlusion:
            if not self.obstacles.is_empty:
                ranges = np.minimum(
                    ranges,
                    self.obstacles.ray_cast(origin, angles, config.max_range_m).distance_m[0],
                )
            if present.any():
                unit = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
                offset = np.asarray(position, dtype=np.float64)[present] - origin
                entry, hits = _ray_disc_entry(
                    offset[None, :, :], unit[:, None, :], self.human_radius_m
                )
                body = np.where(hits, np.maximum(entry, 0.0), np.inf).min(axis=1)
                ranges = np.minimum(ranges, body)
        return Scan(
            time_s=float(time_s),
            origin=np.asarray(origin, dtype=np.float64),
            heading_rad=float(heading_rad),
            fov_deg=config.fov_deg,
            min_range_m=config.min_range_m,
            max_range_m=config.max_range_m,
            ranges_m=ranges,
        )

    def _false_positives(
        self,
        origin: FloatArray,
        heading_rad: float,
        position: FloatArray,
        present: BoolArray,
        rng: np.random.Generator,
    ) -> FloatArray:
        config = self.config
        count = int(rng.poisson(config.false_positives_per_s * self.dt_s))
        u = rng.random((count, 2))
        if count == 0:
            return np.zeros((0, 2))
        near, far = config.min_range_m, config.max_range_m
        # Uniform by area over the annular sector: r^2 uniform between the ranges.
        radius = np.sqrt(near * near + u[:, 0] * (far * far - near * near))
        fov = math.radians(config.fov_deg)
        angle = heading_rad + (u[:, 1] - 0.5) * fov
        unit = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        points = origin + radius[:, None] * unit
        if not config.occlusion:
            return np.asarray(points, dtype=np.float64)
        keep = np.ones(count, dtype=np.bool_)
        if not self.obstacles.is_empty:
            start = np.broadcast_to(origin, points.shape)
            keep &= self.obstacles.segment_distance_m(start, points) > 0.0
        offset = np.asarray(position, dtype=np.float64) - origin
        entry, hits = _ray_disc_entry(offset[None, :, :], unit[:, None, :], self.human_radius_m)
        keep &= ~(hits & present[None, :] & (entry < radius[:, None])).any(axis=1)
        return np.asarray(points[keep], dtype=np.float64)

    # ------------------------------------------------------------------ one step

    def measure(
        self,
        time_s: float,
        robot: RobotState,
        position: FloatArray,
        present: BoolArray,
        rng: np.random.Generator,
    ) -> tuple[SensorFrame, ...]:
        """Measure at ``time_s`` and deliver what is due now.

        Parameters
        ----------
        time_s : float
            The step's time, s (the stamp of this measurement).
        robot : RobotState
            The robot (its position and heading carry the sensor).
        position : array of shape (H, 2)
            True positions of the people, m.
        present : bool array of shape (H,)
            Who is in the scene.
        rng : numpy.random.Generator
            The run's generator.

        Returns
        -------
        tuple of SensorFrame
            The measurements due at ``time_s`` (taken at or before ``time_s - latency_s``),
            oldest first; usually one, none while the first measurement is in flight.
        """
        config = self.config
        position = np.asarray(position, dtype=np.float64)
        if position.shape != (self.n_humans, 2):
            raise InterpnavError(
                f"position must have shape ({self.n_humans}, 2), got {position.shape}"
            )
        origin = robot.position
        heading = robot.heading
        # The draws first, all of them, whatever is seen.
        measured = position
        if config.noise_sigma_m > 0.0:
            measured = position + rng.normal(0.0, config.noise_sigma_m, size=position.shape)
        chance = rng.random(self.n_humans) if self._draws_detection else None
        false_positives = np.zeros((0, 2))
        if config.false_positives_per_s > 0.0:
            false_positives = self._false_positives(origin, heading, position, present, rng)

        fraction = self.visible_fraction(origin, heading, position, present)
        detected = fraction >= config.min_visible_fraction - 1e-12
        if chance is not None:
            offset = position - origin
            detected &= chance < self.detection_probability(np.hypot(offset[:, 0], offset[:, 1]))
        frame = SensorFrame(
            time_s=float(time_s),
            delivered_s=float(time_s),
            measured=np.array(measured, dtype=np.float64),
            detected=detected,
            visible_fraction=fraction,
            false_positives=false_positives,
            scan=None if config.is_ideal else self.scan(time_s, origin, heading, position, present),
        )
        self.last_taken = frame
        if config.latency_s == 0.0:
            return (frame,)
        self._pending.append(frame)
        due = []
        while (
            self._pending and self._pending[0].time_s + config.latency_s <= time_s + _TIME_SLACK_S
        ):
            taken = self._pending.popleft()
            due.append(
                SensorFrame(
                    time_s=taken.time_s,
                    delivered_s=float(time_s),
                    measured=taken.measured,
                    detected=taken.detected,
                    visible_fraction=taken.visible_fraction,
                    false_positives=taken.false_positives,
                    scan=taken.scan,
                )
            )
        return tuple(due)

    def detection_probability(self, distance_m: FloatArray) -> FloatArray:
        """Probability of detecting a detectable person at ``distance_m`` (any shape), m."""
        config = self.config
        near_p = config.detection_probability
        far_p = (
            near_p if config.detection_probability_far is None else config.detection_probability_far
        )
        near, far = config.detection_falloff_m
        share = np.clip((np.asarray(distance_m, dtype=np.float64) - near) / (far - near), 0.0, 1.0)
        return np.asarray(near_p + share * (far_p - near_p), dtype=np.float64)
