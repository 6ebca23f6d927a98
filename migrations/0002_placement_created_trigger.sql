-- The creation event of a placement is written by the database in the same statement as
-- the placement itself: one atomic INSERT instead of a transaction of two.
ALTER TABLE placements ADD COLUMN created_by TEXT NOT NULL DEFAULT '';
ALTER TABLE placements ADD COLUMN created_comment TEXT NOT NULL DEFAULT '';

CREATE TRIGGER placement_created AFTER INSERT ON placements
BEGIN
    INSERT INTO placement_events (placement_id, from_status, to_status, actor, sol, comment, at)
    VALUES (NEW.id, NULL, NEW.status, NEW.created_by, NEW.sol, NEW.created_comment, NEW.created_at);
END;
