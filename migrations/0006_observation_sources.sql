-- The data products an observation was read from (JSON array of product ids), for
-- observations posted as PDS labels; null for observations typed in.
ALTER TABLE observations ADD COLUMN source_products_json TEXT;
