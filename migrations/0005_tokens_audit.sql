-- Bearer tokens. Only the SHA-256 of a token is stored: the token itself is shown once,
-- when it is made. `roles` is a comma-separated subset of viewer, planner, reviewer,
-- operator, admin. A revoked token keeps its row (and its name) for the audit trail.
CREATE TABLE tokens (
    id          INTEGER PRIMARY KEY,
    name        TEXT NOT NULL UNIQUE,
    roles       TEXT NOT NULL,
    sha256      BLOB NOT NULL UNIQUE,
    created_at  TEXT NOT NULL,
    revoked_at  TEXT
);

-- The audit trail: one row for every mutation and every refused attempt. Append-only:
-- the triggers below refuse any UPDATE or DELETE, whoever asks.
CREATE TABLE audit_log (
    id          INTEGER PRIMARY KEY,
    at          TEXT NOT NULL,
    principal   TEXT,
    roles       TEXT NOT NULL,
    action      TEXT NOT NULL,
    method      TEXT NOT NULL,
    path        TEXT NOT NULL,
    resource    TEXT NOT NULL,
    request_id  TEXT NOT NULL,
    outcome     TEXT NOT NULL,
    status      INTEGER NOT NULL,
    detail      TEXT
);
CREATE INDEX audit_log_principal ON audit_log (principal, id);
CREATE INDEX audit_log_resource ON audit_log (resource, id);
CREATE INDEX audit_log_at ON audit_log (at);

CREATE TRIGGER audit_log_no_update BEFORE UPDATE ON audit_log
BEGIN
    SELECT RAISE(ABORT, 'the audit log is append-only');
END;

CREATE TRIGGER audit_log_no_delete BEFORE DELETE ON audit_log
BEGIN
    SELECT RAISE(ABORT, 'the audit log is append-only');
END;

-- The two-person rule compares a reviewer with the plan's creator: make the creator of
-- every plan readable beside its status (it was written by 0002 already).
CREATE INDEX placements_created_by ON placements (created_by);
