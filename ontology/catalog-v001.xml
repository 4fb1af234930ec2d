<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<!-- OASIS XML catalog (the catalog-v001.xml of Protege, ROBOT and the OWL API) resolving the imports of
     soma-alignment.owl offline: SOMA and DUL to the local copy in imports/soma/ (absent from the wheel;
     see ontology/README.md, "SOMA"), the SEC ontology to sec.owl and its individuals module
     (sec-individuals.owl, which imports it; the alignment does not) beside this file. -->
<catalog prefer="public" xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog">
    <uri id="SOMA (collapsed, as published)" name="http://www.ease-crc.org/ont/SOMA.owl" uri="imports/soma/SOMA.owl"/>
    <uri id="DUL (SOMA's copy)" name="http://www.ease-crc.org/ont/DUL.owl" uri="imports/soma/DUL.owl"/>
    <uri id="SEC ontology" name="https://w3id.org/sec/ontology" uri="sec.owl"/>
    <uri id="SEC ontology 1.4.0" name="https://w3id.org/sec/ontology/1.4.0" uri="sec.owl"/>
    <uri id="SEC individuals" name="https://w3id.org/sec/individuals" uri="sec-individuals.owl"/>
    <uri id="SEC individuals 1.4.0" name="https://w3id.org/sec/individuals/1.4.0" uri="sec-individuals.owl"/>
</catalog>
