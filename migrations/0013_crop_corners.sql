-- A tag's crop also keeps the four corners found, in image pixels and the layout's
-- order, as a JSON array of [sample, line] pairs, so that the crop can outline them.
-- Null for a ring, and for crops stored before this column.
ALTER TABLE observation_crops ADD COLUMN corners_json TEXT;
