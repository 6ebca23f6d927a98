-- Idempotency keys of POST requests: a retried request with the same key and body gets
-- the first answer again instead of being carried out twice. A row without a status is a
-- request still in progress. Kept at least 24 hours.
CREATE TABLE idempotency_keys (
    key           TEXT NOT NULL,
    method        TEXT NOT NULL,
    path          TEXT NOT NULL,
    body_sha256   TEXT NOT NULL,
    status        INTEGER,
    content_type  TEXT,
    response      BLOB,
    created_at    TEXT NOT NULL,
    created_unix  INTEGER NOT NULL,
    PRIMARY KEY (key, method, path)
);
