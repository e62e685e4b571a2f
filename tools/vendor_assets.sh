#!/bin/sh
# Refresh the front-end assets the service ships (app/api/static/vendor) and
# the offline map layers (app/export/data/world-50m.json, land-50m.json) from pinned npm
# packages. Run from the repository root; needs node and npm, once, by a
# developer: the product never downloads anything at run time.
set -e
SWAGGER_UI=5.36.0 REDOC=2.5.4 LEAFLET=1.9.4 WORLD_ATLAS=2.0.2
work=$(mktemp -d)
(cd "$work" && npm init -y >/dev/null && npm install --silent --no-audit --no-fund \
  "swagger-ui-dist@$SWAGGER_UI" "redoc@$REDOC" "leaflet@$LEAFLET" "world-atlas@$WORLD_ATLAS")
n="$work/node_modules" v=app/api/static/vendor
mkdir -p "$v/swagger-ui" "$v/redoc" "$v/leaflet/images"
cp "$n/swagger-ui-dist/swagger-ui-bundle.js" "$n/swagger-ui-dist/swagger-ui.css" "$n/swagger-ui-dist/LICENSE" \
   "$n/swagger-ui-dist/NOTICE" "$n/swagger-ui-dist/favicon-32x32.png" "$v/swagger-ui/"
cp "$n/redoc/bundles/redoc.standalone.js" "$n/redoc/bundles/redoc.standalone.js.LICENSE.txt" "$n/redoc/LICENSE" "$v/redoc/"
cp "$n/leaflet/dist/leaflet.js" "$n/leaflet/dist/leaflet.css" "$n/leaflet/LICENSE" "$v/leaflet/"
cp "$n/leaflet/dist/images/"* "$v/leaflet/images/"
# The bundles end with a source-map comment; the maps are not shipped.
sed -i '/^\/\/# sourceMappingURL=/d' "$v/swagger-ui/swagger-ui-bundle.js" "$v/redoc/redoc.standalone.js" "$v/leaflet/leaflet.js"
sed -i 's#/\*\# sourceMappingURL=[^*]*\*/##' "$v/swagger-ui/swagger-ui.css"
# ReDoc's sidebar footer loads its logo from cdn.redoc.ly; an empty data URL
# fails to load, and ReDoc then hides the image: no request leaves the host.
sed -i 's#https://cdn.redoc.ly/redoc/logo-mini.svg#data:,#' "$v/redoc/redoc.standalone.js"
cp "$n/world-atlas/land-50m.json" app/export/data/land-50m.json
printf 'swagger-ui-dist %s\nredoc %s\nleaflet %s\nworld-atlas %s\n' "$SWAGGER_UI" "$REDOC" "$LEAFLET" "$WORLD_ATLAS" > "$v/VERSIONS"
python3 tools/world_lines.py "$n/world-atlas/countries-50m.json"
rm -rf "$work"
