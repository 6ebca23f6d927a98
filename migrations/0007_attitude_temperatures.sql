-- The rover's attitude and the arm's temperatures when an observation's images were
-- taken: the gravity direction in the rover frame (a unit vector, null when not given)
-- and the joint temperatures (JSON object name -> degrees Celsius, null when not given).
-- Arm droop changes with tilt, so placements may prefer vectors measured at a similar
-- attitude; the correction vector carries its observation's gravity for that lookup.
ALTER TABLE observations ADD COLUMN gravity_x_rover REAL;
ALTER TABLE observations ADD COLUMN gravity_y_rover REAL;
ALTER TABLE observations ADD COLUMN gravity_z_rover REAL;
ALTER TABLE observations ADD COLUMN temperatures_c_json TEXT;
ALTER TABLE corrections ADD COLUMN gravity_x_rover REAL;
ALTER TABLE corrections ADD COLUMN gravity_y_rover REAL;
ALTER TABLE corrections ADD COLUMN gravity_z_rover REAL;
-- The fiducial each correction was measured with, so that reports can follow one tool
-- (copied from its observation; the vector's observation never changes).
ALTER TABLE corrections ADD COLUMN fiducial TEXT;
UPDATE corrections SET fiducial = (SELECT o.fiducial FROM observations o WHERE o.id = corrections.observation_id);
