"""Domains and helpers the tests share: a line and a dead-end corridor with known answers."""
