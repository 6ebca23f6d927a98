-- Integrity of the uplink.
--
-- At approval a plan's uplink content is frozen as canonical JSON (RFC 8785) and its
-- SHA-256 recorded here; the product is rebuilt from the immutable plan row and checked
-- against this hash at uplink and by `epec check`. Plans approved before this migration
-- have none (they are refused at uplink: approve a superseding plan).
ALTER TABLE placements ADD COLUMN content_sha256 TEXT;

-- The approval's and the uplink's events record the hash they approved and uplinked.
ALTER TABLE placement_events ADD COLUMN content_sha256 TEXT;

-- The reviewer's queue: a rover's placements newest first, by status.
CREATE INDEX placements_rover_status ON placements (rover_id, status, id);

-- Refusals without a valid token are coalesced to one row per peer, route and minute:
-- `count` is how many requests the row stands for (1 for every other row).
ALTER TABLE audit_log ADD COLUMN count INTEGER NOT NULL DEFAULT 1 CHECK (count >= 1);

-- Expired idempotency keys are removed by a background task through this index, not by
-- a scan on every request.
CREATE INDEX idempotency_keys_created ON idempotency_keys (created_unix);

-- The frozen uplink product itself (the canonical JSON the hash is of), written at
-- approval and served byte for byte afterwards.
ALTER TABLE placements ADD COLUMN uplink_product TEXT;
