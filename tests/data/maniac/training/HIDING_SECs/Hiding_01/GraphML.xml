<?xml version='1.0' encoding='UTF-8'?>
<GraphML>
  <ReplaceObject>
    <Object id="3" obj="Bowl"/>
    <Object id="4" obj="Ball"/>
    <Object id="9" obj="Hand"/>
    <Object id="9" obj="Arm"/>
    <Object id="20" obj="Cup"/>
  </ReplaceObject>
 <KeyFrame ID="100">
  <Node pos_X="108" pos_Y="217" pos_Z="0" type="Unknown" id="3"/>
  <Node pos_X="116" pos_Y="136" pos_Z="0" type="Unknown" id="4"/>
  <Node pos_X="40" pos_Y="60" pos_Z="0" type="Unknown" id="9"/>
  <Edge target="4" relation="NoConnection" source="3"/>
  <Edge target="9" relation="NoConnection" source="3"/>
  <Edge target="9" relation="NoConnection" source="4"/>
 </KeyFrame>
 <KeyFrame ID="180">
  <Node pos_X="108" pos_Y="217" pos_Z="0" type="Unknown" id="3"/>
  <Node pos_X="116" pos_Y="136" pos_Z="0" type="Unknown" id="4"/>
  <Node pos_X="104" pos_Y="210" pos_Z="0" type="Unknown" id="9"/>
  <Edge target="4" relation="NoConnection" source="3"/>
  <Edge target="9" relation="Touching" source="3"/>
  <Edge target="9" relation="NoConnection" source="4"/>
 </KeyFrame>
 <KeyFrame ID="240">
  <Node pos_X="115" pos_Y="140" pos_Z="0" type="Unknown" id="3"/>
  <Node pos_X="110" pos_Y="142" pos_Z="0" type="Unknown" id="9"/>
  <Edge target="9" relation="Touching" source="3"/>
 </KeyFrame>
 <KeyFrame ID="300">
  <Node pos_X="115" pos_Y="140" pos_Z="0" type="Unknown" id="3"/>
  <Node pos_X="50" pos_Y="70" pos_Z="0" type="Unknown" id="9"/>
  <Edge target="9" relation="NoConnection" source="3"/>
 </KeyFrame>
</GraphML>
