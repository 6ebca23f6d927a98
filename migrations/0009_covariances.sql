-- Uncertainty of correction vectors.
--
-- Each stereo pair states the σ of its fiducial detection (pixels); pairs stored before
-- this migration get the default, 0.3 px. Each correction vector keeps its 3x3 covariance
-- (m², the upper triangle: xx, xy, xz, yy, yz, zz): the stereo position's, from the pair's
-- pixel σ, plus the kinematic position's, from the arm model's joint-reading σ. Vectors
-- stored before this migration have none (null).
ALTER TABLE stereo_pairs ADD COLUMN pixel_sigma_px REAL NOT NULL DEFAULT 0.3;
-- What the fiducial detector said of its detection (JSON: saturation_fraction, contrast,
-- score; null when not given).
ALTER TABLE observations ADD COLUMN detector_json TEXT;
ALTER TABLE corrections ADD COLUMN cov_xx_m2 REAL;
ALTER TABLE corrections ADD COLUMN cov_xy_m2 REAL;
ALTER TABLE corrections ADD COLUMN cov_xz_m2 REAL;
ALTER TABLE corrections ADD COLUMN cov_yy_m2 REAL;
ALTER TABLE corrections ADD COLUMN cov_yz_m2 REAL;
ALTER TABLE corrections ADD COLUMN cov_zz_m2 REAL;
