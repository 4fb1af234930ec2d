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
  <Node pos_X="0.01" pos_Y="-0.2"