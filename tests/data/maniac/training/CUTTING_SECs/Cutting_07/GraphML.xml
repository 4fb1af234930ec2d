<?xml version='1.0' encoding='UTF-8'?>
<GraphML>
  <ReplaceObject>
    <Object id="1" obj="Knife"/>
    <Object id="6" obj="Cucumber"/>
    <Object id="8" obj="Hand"/>
  </ReplaceObject>
 <KeyFrame ID="500">
  <Node pos_X="0.2" pos_Y="0.1" pos_Z="0.9" type="Unknown" id="1"/>
  <Node pos_X="0.0" pos_Y="0.0" pos_Z="1.0" type="Unknown" id="6"/>
  <Node pos_X="0.21" pos_Y="0.11" pos_Z="0.91" type="Unknown" id="8"/>
  <Edge target="6" relation="NoConnection" source="1"/>
  <Edge target="8" relation="Touching" source="1"/>
  <Edge target="8" relation="NoConnection" source="6"/>
 </KeyFrame>
 <KeyFrame ID="520">
  <Node pos_X="0.05" pos_Y="0.0" pos_Z="1.0" type="Unknown" id="1"/>
  <Node pos_X="0.0" pos_Y="0.0" pos_Z="1.0" type="Unknown" id="6"/>
  <Node pos_X="0.06" pos_Y="0.01" pos_Z="1.01" type="Unknown" id="8"/>
  <Edge target="6" relation="Touching" source="1"/>
  <Edge target="8" relation="Touching" source="1"/>
  <Edge target="8" relation="NoConnection" source="6"/>
 </KeyFrame>
 <KeyFrame ID="560">
  <Node pos_X="0.2" pos_Y="0.1" pos_Z="0.9" type="Unknown" id="1"/>
  <Node pos_X="0.0" pos_Y="0.0" pos_Z="1.0" type="Unknown" id="6"/>
  <Node pos_X="0.21" pos_Y="0.11" pos_Z="0.91" type="Unknown" id="8"/>
  <Edge target="6" relation="NoConnection" source="1"/>
  <Edge target="8" relation="Touching" source="1"/>
  <Edge target="8" relation="NoConnection" source="6"/>
 </KeyFrame>
</GraphML>
