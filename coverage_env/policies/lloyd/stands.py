"""View stands: places a robot can reach from which it sees a cell it cannot drive to.

:class:`ViewStands`, a part of :class:`~coverage_env.policies.GeodesicLloydPolicy`:

* :meth:`ViewStands._view_points` -- frontier cells the configuration space excludes (slots
  narrower than the body, cells next to walls) or that lie in free pockets no robot's part
  of the configuration space holds, each paired with a free configuration within
  ``view_reach`` that sees it (:func:`~.sight.sees_line`); made once a step.
* :meth:`ViewStands._last_views` -- the last resort: every unexplored cell next to seen
  free space, paired with the nearest stand within ``last_reach`` of the team's shortest
  sensor range whose ray (:func:`~.sight.nearest_view_rays`) crosses no cell more likely
  wall than free; made for the team every ``last_every`` steps.
* :meth:`ViewStands._nearest_stand` -- the stand nearest a robot along the configuration
  space, teammates' claims avoided unless only they are left.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from .sight import nearest_view, nearest_view_rays, sees_each

__all__ = ["ViewStands", "nearest", "stand_mask"]

LN2 = math.log(2.0)


def nearest(score: np.ndarray) -> int:
    """The vertex of the smallest finite ``score``, or -1 where none is finite."""
    best = int(np.argmin(score))
    return best if np.isfinite(score[best]) else -1


def stand_mask(stand: np.ndarray, claimed: np.ndarray) -> np.ndarray:
    """Per vertex, the view stands ``stand``, less those teammates claimed unless that
    leaves none."""
    mask = np.zeros(claimed.shape, bool)
    mask[stand] = True
    if (mask & ~claimed).any():
        mask &= ~claimed
    return mask


class ViewStands:
    """The view stands of the reference policy (a mixin of
    :class:`~coverage_env.policies.GeodesicLloydPolicy`; see the module docstring)."""

    def _nearest_stand(self, nav, p, stand, watch_of, claimed) -> tuple[int, int]:
        """The stand nearest the robot along the configuration space, teammates' claims
        avoided unless only they are left, and the cell it watches: ``(stand, watch)``, or
        ``(-1, -1)`` where none is reachable."""
        mask = stand_mask(stand, claimed)
        best = nearest(np.where(mask, self.cspace.distance_from(nav, p, toward=mask)[0], np.inf))
        if best < 0:
            return -1, -1
        return best, int(watch_of[np.flatnonzero(stand == best)[0]])

    def _our_parts(self, nav, positions) -> np.ndarray:
        """Bool grid: the configuration space's free cells in a part (4-connected) that a
        robot stands in."""
        part, _ = ndimage.label(~nav.blocked.reshape(self.shape))
        ours = np.zeros(int(part.max()) + 1, bool)
        for p in positions:
            ours[part[self.cspace.cell(p)]] = True
        ours[0] = False
        return ours[part]

    def _last_views(self, nav, occ, positions):
        """The last resort, for a robot with no frontier cell and no view stand to go to:
        every unexplored cell not more likely wall than free that is, or touches (8
        neighbours), a cell seen more likely free, paired with the nearest stand within
        ``last_reach`` of the team's shortest sensor range, in a part a robot stands in, whose
        segment to the cell's centre or to a point a tenth inside one of its corners
        crosses no cell more likely wall than free (the lidar's ray walker; never-seen
        cells may be crossed: nothing else is left).  ``(stands, watched)``, bans not
        applied (the caller filters its own), or ``(None, None)``.

        Made for the team at most every ``last_every`` steps (25 ms on Willow at 0.2 m
        with 2,700 such cells; robots with nothing to do ask every step) and, between,
        less the cells explored since."""
        t = self.t
        if self._last is None or t - self._last[0] >= self.config.last_every:
            self._last = (t, *self._last_views_now(nav, occ, positions))
        _, stand, watched = self._last
        if stand is None:
            return None, None
        ent = self._maps[0].ravel()
        left = ent[watched] * LN2 >= self.scenario.tau
        return (stand[left], watched[left]) if left.any() else (None, None)

    def _last_views_now(self, nav, occ, positions):
        ent, _ = self._maps
        passable = occ <= 0.5
        cand = (ent * LN2 >= self.scenario.tau) & passable
        cand &= ndimage.binary_dilation(occ < 0.5, structure=np.ones((3, 3), bool))
        fi, fj = np.nonzero(cand)
        if fi.size == 0:
            return None, None
        usable = self._our_parts(nav, positions)
        di, dj = self._last_offsets
        out = np.full((fi.size, 2), -1, np.int64)
        nearest_view_rays(fi.astype(np.int64), fj.astype(np.int64), di, dj, usable, passable,
                          self._last_reach / self.h, self._ray_buf, out)
        got = out[:, 0] >= 0
        if not got.any():
            return None, None
        ny = self.shape[1]
        return out[got, 0] * ny + out[got, 1], fi[got] * ny + fj[got]

    def _view_points(self, nav, occ, allowed, positions):
        """Frontier cells inside the configuration space's obstacles (narrow gaps, next to
        walls) or in free pockets no robot's part holds, paired with a free configuration
        within ``view_reach`` that sees them (only cells with occupancy up to
        ``sight_limit`` on the straight line): ``(stands, watched)`` vertex arrays, or
        ``(None, None)``.  Once per step.

        The nearest free configuration is tried first.  Where it does not see the cell, or
        lies in a part of the configuration space no robot stands in (a pocket behind the
        gap), the nearest one within ``view_reach`` that does and that a robot's part holds
        is taken instead (:func:`~.sight.nearest_view`, compiled)."""
        if self._views is not None:
            return self._views
        self._views = (None, None)
        if nav.blocked.all():
            return self._views
        ny = self.shape[1]
        blocked = nav.blocked.reshape(self.shape)
        ours = self._our_parts(nav, positions)  # the parts of the configuration space the robots stand in
        out_of_reach = nav.blocked | ~ours.ravel()  # free pockets no robot's part holds: no path leads there either
        f = np.flatnonzero(self._frontier().ravel() & out_of_reach & allowed)
        if f.size == 0:
            return self._views
        dist, (si, sj) = ndimage.distance_transform_edt(blocked, return_indices=True)
        fi, fj = f // ny, f % ny
        keep = dist[fi, fj] * self.h <= self.config.view_reach
        fi, fj, f = fi[keep], fj[keep], f[keep]
        si, sj = si[fi, fj], sj[fi, fj]
        s = self._sight
        lim = self.config.sight_limit
        seen = np.empty(f.size, bool)
        sees_each(si, sj, fi, fj, occ, s, lim, seen)  # the line's cells (sees_line)
        usable = seen & ours[si, sj]
        retry = np.flatnonzero(~usable)
        if retry.size:
            di, dj = self._view_offsets
            out = np.full((retry.size, 2), -1, np.int64)
            nearest_view(fi[retry], fj[retry], di, dj, ours, occ, s, lim, out)
            got = out[:, 0] >= 0
            si[retry[got]], sj[retry[got]] = out[got, 0], out[got, 1]
            seen[retry[got]] = True
        if seen.any():
            self._views = ((si * ny + sj)[seen], f[seen])
        return self._views
