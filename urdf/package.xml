<?xml version="1.0"?>
<package format="2">
  <name>drake_synergy</name>
  <version>0.1.0</version>
  <description>Hand and object models of drake_synergy.</description>
  <maintainer email="maintainers@drake-synergy.invalid">drake_synergy maintainers</maintainer>
  <license>BSD-3-Clause</license>
</package>
