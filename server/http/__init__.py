"""HTTP edge pieces the app factory installs: error rendering, request guards, log redaction."""
