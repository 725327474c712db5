"""Spinning LiDAR models with the real beam layouts."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Scanner:
    """A spinning multi-beam LiDAR; ``elevations_deg`` from the top beam (ring 0) down."""

    name: str
    elevations_deg: np.ndarray
    n_columns: int             # firings per revolution (horizontal resolution)
    max_range: float = 100.0
    min_range: float = 0.5
    range_noise: float = 0.01  # m, 1 sigma
    dropout: float = 0.02      # fraction of returns lost
    period_s: float = 0.1      # one revolution (10 Hz)
    clockwise: bool = False    # spin seen from above (real Velodynes spin clockwise)
    first_azimuth_deg: float = 0.0  # where a sweep starts (0 = forward, 180 = behind)

    @property
    def n_beams(self) -> int:
        return len(self.elevations_deg)

    def azimuths(self) -> np.ndarray:
        """Azimuth [rad] of each firing column, in firing order."""
        turn = 2 * np.pi * np.arange(self.n_columns) / self.n_columns
        return np.radians(self.first_azimuth_deg) + (-turn if self.clockwise else turn)


SCANNERS: dict[str, Scanner] = {
    'vlp16': Scanner('vlp16', np.linspace(15.0, -15.0, 16), 1800, max_range=100.0,
                     range_noise=0.015),
    # KITTI's HDL-64E: clockwise, sweeps cut behind the car (kiss-icp's KITTI-raw convention)
    'hdl64': Scanner('hdl64', np.linspace(2.0, -24.8, 64), 1875, max_range=120.0,
                     range_noise=0.01, clockwise=True, first_azimuth_deg=180.0),
    'os1-128': Scanner('os1-128', np.linspace(22.5, -22.5, 128), 1024, max_range=120.0,
                       range_noise=0.015),
}
