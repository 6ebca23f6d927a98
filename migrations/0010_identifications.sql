-- Identifications: DH-Tune / HIPS-like fits of a rover's models to its stored sightings.
-- Append only. The result (estimates, standard errors, unidentifiable combinations,
-- residuals, diagnosis, and the adjusted models as they would be proposed) is JSON in the
-- service's shape; the observations used are listed by id.
CREATE TABLE identifications (
    id                    INTEGER PRIMARY KEY,
    rover_id              INTEGER NOT NULL REFERENCES rovers(id),
    scope                 TEXT NOT NULL CHECK (scope IN ('arm', 'camera', 'both')),
    sol_min               INTEGER,
    sol_max               INTEGER,
    prior_scale           REAL NOT NULL CHECK (prior_scale > 0),
    arm_model_id          INTEGER NOT NULL REFERENCES arm_models(id),
    stereo_pair_id        INTEGER NOT NULL REFERENCES stereo_pairs(id),
    observation_ids_json  TEXT NOT NULL,
    result_json           TEXT NOT NULL,
    actor                 TEXT NOT NULL,
    created_at            TEXT NOT NULL
);
CREATE INDEX identifications_rover ON identifications(rover_id, id);

-- A model version proposed from an identification. It becomes a version (and current)
-- only when a second person approves it: approved_by differs from proposed_by.
CREATE TABLE model_proposals (
    id                 INTEGER PRIMARY KEY,
    identification_id  INTEGER NOT NULL REFERENCES identifications(id),
    rover_id           INTEGER NOT NULL REFERENCES rovers(id),
    kind               TEXT NOT NULL CHECK (kind IN ('arm_model', 'stereo_pair')),
    model_json         TEXT NOT NULL,
    proposed_by        TEXT NOT NULL,
    proposed_at        TEXT NOT NULL,
    status             TEXT NOT NULL CHECK (status IN ('proposed', 'approved')),
    approved_by        TEXT,
    approved_at        TEXT,
    version            INTEGER,
    CHECK (status = 'proposed' OR (approved_by IS NOT NULL AND approved_by <> proposed_by))
);
CREATE INDEX model_proposals_identification ON model_proposals(identification_id, id);
