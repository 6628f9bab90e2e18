"""The package version.

In a module of its own, so that any module can read it without importing the
package (and through it the learner).
"""
__version__ = "0.1.0"
