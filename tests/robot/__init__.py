"""Tests of keytraj robot (a package, so that its conftest is not the suite's ``conftest``)."""
