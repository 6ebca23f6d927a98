-- Full-pose fiducials and cached corrections.
--
-- An observation of a fiducial with a corner layout keeps its corners' pixels and what
-- the fit made of them (JSON: corners with their triangulation and residuals, the
-- kinematic and fitted rotations, the pose correction); null for a point observation,
-- whose left/right pixel columns hold the fiducial's pixels (for a corner observation they
-- hold the corners' mean pixel). Its correction vector carries the pose correction's
-- rotation and pointing (JSON {"rotation": 3x3 row-major, "pointing_correction_rad":
-- [azimuth, elevation]}) so that placements can apply it.
ALTER TABLE observations ADD COLUMN pose_json TEXT;
ALTER TABLE corrections ADD COLUMN pose_correction_json TEXT;

-- A cached correction: accepted observations of one arm pose (one fiducial, joints within
-- a tolerance, one arm-model and stereo-pair version) averaged into one estimate. Append
-- only: caching again makes a new row; the observations it averages stay in history.
-- The anchor is the mean seen position, the vector mean kinematic minus mean seen; the
-- detail (members, spread, running spread, plateau count, request) is JSON.
CREATE TABLE cached_corrections (
    id                    INTEGER PRIMARY KEY,
    rover_id              INTEGER NOT NULL REFERENCES rovers(id),
    fiducial              TEXT NOT NULL,
    arm_model_id          INTEGER NOT NULL REFERENCES arm_models(id),
    stereo_pair_id        INTEGER NOT NULL REFERENCES stereo_pairs(id),
    kind                  TEXT NOT NULL CHECK (kind IN ('pose', 'position')),
    count                 INTEGER NOT NULL CHECK (count >= 2),
    sol                   INTEGER NOT NULL CHECK (sol >= 0),
    x_m                   REAL NOT NULL,
    y_m                   REAL NOT NULL,
    z_m                   REAL NOT NULL,
    cx_m                  REAL NOT NULL,
    cy_m                  REAL NOT NULL,
    cz_m                  REAL NOT NULL,
    pose_correction_json  TEXT,
    detail_json           TEXT NOT NULL,
    actor                 TEXT NOT NULL,
    created_at            TEXT NOT NULL
);
CREATE INDEX cached_corrections_rover ON cached_corrections(rover_id, id);
