-- epec schema, version 1. Append-only where history matters: model versions, observations,
-- corrections and placement events are never updated in place (placements carry their
-- current status; every change of it is an event row).

CREATE TABLE rovers (
    id           INTEGER PRIMARY KEY,
    name         TEXT NOT NULL UNIQUE,
    display_name TEXT NOT NULL,
    notes        TEXT NOT NULL DEFAULT '',
    created_at   TEXT NOT NULL
);

CREATE TABLE arm_models (
    id         INTEGER PRIMARY KEY,
    rover_id   INTEGER NOT NULL REFERENCES rovers(id),
    version    INTEGER NOT NULL CHECK (version >= 1),
    model_json TEXT NOT NULL,
    created_at TEXT NOT NULL,
    UNIQUE (rover_id, version)
);

CREATE TABLE stereo_pairs (
    id          INTEGER PRIMARY KEY,
    rover_id    INTEGER NOT NULL REFERENCES rovers(id),
    name        TEXT NOT NULL,
    version     INTEGER NOT NULL CHECK (version >= 1),
    left_model  TEXT NOT NULL,   -- JPL camera-model text
    right_model TEXT NOT NULL,
    notes       TEXT NOT NULL DEFAULT '',
    created_at  TEXT NOT NULL,
    UNIQUE (rover_id, name, version)
);

CREATE TABLE observations (
    id                      INTEGER PRIMARY KEY,
    rover_id                INTEGER NOT NULL REFERENCES rovers(id),
    sol                     INTEGER NOT NULL CHECK (sol >= 0),
    purpose                 TEXT NOT NULL CHECK (purpose IN ('observation', 'verification')),
    fiducial                TEXT NOT NULL,
    joints_json             TEXT NOT NULL,
    arm_model_id            INTEGER NOT NULL REFERENCES arm_models(id),
    stereo_pair_id          INTEGER NOT NULL REFERENCES stereo_pairs(id),
    left_x_px               REAL NOT NULL,
    left_y_px               REAL NOT NULL,
    right_x_px              REAL NOT NULL,
    right_y_px              REAL NOT NULL,
    kin_x_m                 REAL NOT NULL,
    kin_y_m                 REAL NOT NULL,
    kin_z_m                 REAL NOT NULL,
    vis_x_m                 REAL NOT NULL,
    vis_y_m                 REAL NOT NULL,
    vis_z_m                 REAL NOT NULL,
    ray_gap_m               REAL NOT NULL,
    convergence_angle_rad   REAL NOT NULL,
    range_left_m            REAL NOT NULL,
    range_right_m           REAL NOT NULL,
    reprojection_left_px    REAL NOT NULL,
    reprojection_right_px   REAL NOT NULL,
    predicted_sigma_m       REAL NOT NULL,
    flags_json              TEXT NOT NULL,
    accepted                INTEGER NOT NULL CHECK (accepted IN (0, 1)),
    created_at              TEXT NOT NULL
);
CREATE INDEX observations_rover_sol ON observations(rover_id, sol);

CREATE TABLE corrections (
    id              INTEGER PRIMARY KEY,
    rover_id        INTEGER NOT NULL REFERENCES rovers(id),
    observation_id  INTEGER NOT NULL UNIQUE REFERENCES observations(id),
    sol             INTEGER NOT NULL,
    arm_model_id    INTEGER NOT NULL REFERENCES arm_models(id),
    stereo_pair_id  INTEGER NOT NULL REFERENCES stereo_pairs(id),
    x_m             REAL NOT NULL,   -- anchor: the stereo position p_vis
    y_m             REAL NOT NULL,
    z_m             REAL NOT NULL,
    cx_m            REAL NOT NULL,   -- c = p_kin - p_vis
    cy_m            REAL NOT NULL,
    cz_m            REAL NOT NULL,
    norm_m          REAL NOT NULL,
    cell_key        INTEGER NOT NULL,
    accepted        INTEGER NOT NULL CHECK (accepted IN (0, 1)),
    created_at      TEXT NOT NULL
);
CREATE INDEX corrections_rover_sol ON corrections(rover_id, sol);
CREATE INDEX corrections_rover_cell ON corrections(rover_id, cell_key);

-- R*Tree over the anchors; its id is the correction's id. Coordinates are stored as 32-bit
-- floats rounded outward, so it narrows a query and the exact distance test is done on the
-- REAL columns above.
CREATE VIRTUAL TABLE corrections_rtree USING rtree(id, min_x, max_x, min_y, max_y, min_z, max_z);

CREATE TABLE placements (
    id                     INTEGER PRIMARY KEY,
    rover_id               INTEGER NOT NULL REFERENCES rovers(id),
    sol                    INTEGER NOT NULL CHECK (sol >= 0),
    tool                   TEXT NOT NULL,
    arm_model_id           INTEGER NOT NULL REFERENCES arm_models(id),
    stereo_pair_id         INTEGER REFERENCES stereo_pairs(id),
    status                 TEXT NOT NULL CHECK (status IN ('proposed', 'approved', 'uplinked', 'verified', 'needs_iteration', 'rejected', 'superseded')),
    iteration              INTEGER NOT NULL CHECK (iteration >= 1),
    previous_placement_id  INTEGER REFERENCES placements(id),
    plan_json              TEXT NOT NULL,   -- target, correction, joints, warnings (immutable)
    created_at             TEXT NOT NULL,
    updated_at             TEXT NOT NULL
);
CREATE INDEX placements_rover ON placements(rover_id, id);

CREATE TABLE placement_events (
    id            INTEGER PRIMARY KEY,
    placement_id  INTEGER NOT NULL REFERENCES placements(id),
    from_status   TEXT,
    to_status     TEXT NOT NULL,
    actor         TEXT NOT NULL,
    sol           INTEGER NOT NULL,
    comment       TEXT NOT NULL,
    at            TEXT NOT NULL
);
CREATE INDEX placement_events_placement ON placement_events(placement_id, id);

CREATE TABLE verifications (
    id                 INTEGER PRIMARY KEY,
    placement_id       INTEGER NOT NULL REFERENCES placements(id),
    observation_id     INTEGER NOT NULL UNIQUE REFERENCES observations(id),
    sol                INTEGER NOT NULL,
    final_error_m      REAL NOT NULL,
    tolerance_m        REAL NOT NULL,
    source_distance_m  REAL,             -- distance to the vector the plan applied, for the locality model
    status             TEXT NOT NULL CHECK (status IN ('verified', 'needs_iteration')),
    next_placement_id  INTEGER REFERENCES placements(id),
    created_at         TEXT NOT NULL
);
CREATE INDEX verifications_placement ON verifications(placement_id);
