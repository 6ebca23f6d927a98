-- Observations made from the images keep a small crop of each image around the
-- fiducial (at most 128 × 128 pixels, a 16-bit grey PNG of the sensor's values), with
-- where the fiducial was found and where the arm predicted it, in image pixels.
CREATE TABLE observation_crops (
    observation_id INTEGER NOT NULL REFERENCES observations (id),
    eye TEXT NOT NULL CHECK (eye IN ('left', 'right')),
    png BLOB NOT NULL,
    origin_sample_px INTEGER NOT NULL,
    origin_line_px INTEGER NOT NULL,
    found_sample_px REAL NOT NULL,
    found_line_px REAL NOT NULL,
    predicted_sample_px REAL NOT NULL,
    predicted_line_px REAL NOT NULL,
    PRIMARY KEY (observation_id, eye)
);
