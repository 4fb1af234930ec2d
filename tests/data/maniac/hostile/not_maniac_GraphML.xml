<?xml version="1.0"?>
<graphml xmlns="http://graphml.graphdrawing.org/xmlns"/>
