<?xml version='1.0' encoding='UTF-8'?>
<GraphML>
  <ReplaceObject><Object id="1" obj="Hand"/><Object id="2" obj="Cup"/></ReplaceObject>
 <KeyFrame ID="1">
  <Node pos_X="0" pos_Y="0" pos_Z="1" type="Unknown" id="1"/>
  <Node pos_X="0" pos_Y="0" pos_Z="1" type="Unknown" id="1"/>
  <Edge target="1" relation="Touching" source="1"/>
 </KeyFrame>
</GraphML>
