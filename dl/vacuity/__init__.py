"""Vacuity checks: a proof that says nothing about the system is reported, never passed off as safety (#22)."""
