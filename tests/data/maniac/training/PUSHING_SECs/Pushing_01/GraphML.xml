<?xml version='1.0' encoding='UTF-8'?>
<GraphML>
  <ReplaceObject>
    <Object id="2" obj="null"/>
    <Object id="5" obj="Box"/>
    <Object id="7" obj="null"/>
    <Object id="11" obj="Hand"/>
    <Object id="12" obj="Hand"/>
  </ReplaceObject>
 <KeyFrame ID="10">
  <Node pos_X="0.01" pos_Y="-0.2" pos_Z="1.1" type="Unknown" id="2"/>
  <Node pos_X="0.1" pos_Y="-0.1" pos_Z="0.9" type="Unknown" id="5"/>
  <Node pos_X="-0.3" pos_Y="0.2" pos_Z="0.7" type="Unknown" id="11"/>
  <Edge target="5" relation="Touching" source="2"/>
  <Edge target="11" relation="NoConnection" source="2"/>
  <Edge target="11" relation="NoConnection" source="5"/>
 </KeyFrame>
 <KeyFrame ID="20">
  <Node pos_X="0.01" pos_Y="-0.2" pos_Z="1.1" type="Unknown" id="2"/>
  <Node pos_X="0.1" pos_Y="-0.1" pos_Z="0.9" type="Unknown" id="5"/>
  <Node pos_X="0.05" pos_Y="-0.05" pos_Z="0.85" type="Unknown" id="11"/>
  <Edge target="5" relation="Touching" source="2"/>
  <Edge target="11" relation="NoConnection" source="2"/>
  <Edge target="11" relation="Touching" source="5"/>
 </KeyFrame>
 <KeyFrame ID="35">
  <Node pos_X="0.01" pos_Y="-0.2" pos_Z="1.1" type="Unknown" id="2"/>
  <Node pos_X="0.3" pos_Y="-0.1" pos_Z="0.9" type="Unknown" id="5"/>
  <Node pos_X="0.25" pos_Y="-0.05" pos_Z="0.85" type="Unknown" id="11"/>
  <Node pos_X="0.5" pos_Y="0.4" pos_Z="1.2" type="Unknown" id="7"/>
  <Edge target="5" relation="Touching" source="2"/>
  <Edge target="11" relation="NoConnection" source="2"/>
  <Edge target="7" relation="Touching" source="2"/>
  <Edge target="11" relation="Touching" source="5"/>
  <Edge target="7" relation="NoConnection" source="5"/>
  <Edge target="7" relation="NoConnection" source="11"/>
 </KeyFrame>
 <KeyFrame ID="41">
  <Node pos_X="0.01" pos_Y="-0.2" pos_Z="1.1" type="Unknown" id="2"/>
  <Node pos_X="0.3" pos_Y="-0.1" pos_Z="0.9" type="Unknown" id="5"/>
  <Node pos_X="-0.2" pos_Y="0.1" pos_Z="0.7" type="Unknown" id="11"/>
  <Edge target="5" relation="Touching" source="2"/>
  <Edge target="11" relation="NoConnection" source="2"/>
  <Edge target="11" relation="NoConnection" source="5"/>
 </KeyFrame>
</GraphML>
