# openapi-python-client settings for the client .ci/client.sh generates: the SVG plots,
# the detection crops (PNG) and the review page come back as bytes (the generator parses
# JSON bodies only).
content_type_overrides:
  image/svg+xml: application/octet-stream
  text/html: application/octet-stream
  image/png: application/octet-stream
