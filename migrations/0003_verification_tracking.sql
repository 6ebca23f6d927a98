-- The difference between the joints a verification reported and the uplinked plan's
-- (JSON array, radians, each the short way round). Verifications beyond the tracking
-- tolerance are refused and never stored; older rows have none recorded.
ALTER TABLE verifications ADD COLUMN joint_tracking_json TEXT;
