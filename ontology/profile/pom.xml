<?xml version="1.0" encoding="UTF-8"?>
<!-- Fetches the OWL API for the OWL 2 DL profile check of `sec ontology check`
     (sec_format.ontology.checks): mvn -q dependency:copy-dependencies -->
<project xmlns="http://maven.apache.org/POM/4.0.0"
         xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
         xsi:schemaLocation="http://maven.apache.org/POM/4.0.0 http://maven.apache.org/xsd/maven-4.0.0.xsd">
  <modelVersion>4.0.0</modelVersion>
  <groupId>io.github.sec</groupId>
  <artifactId>sec-profile-check</artifactId>
  <version>1.1.0</version>
  <packaging>pom</packaging>
  <dependencies>
    <dependency>
      <groupId>net.sourceforge.owlapi</groupId>
      <artifactId>owlapi-distribution</artifactId>
      <version>5.5.1</version>
    </dependency>
  </dependencies>
</project>
