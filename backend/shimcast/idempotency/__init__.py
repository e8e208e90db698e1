"""Idempotency-Key: a POST retried with the same key is answered once."""
