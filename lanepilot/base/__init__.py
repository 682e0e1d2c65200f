"""The ground floor: config, its schema, the message codecs and process plumbing. Imports nothing of
lanepilot above it."""
