<?xml version="1.0"?>
<!DOCTYPE GraphML [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>
<GraphML><ReplaceObject><Object id="1" obj="&xxe;"/></ReplaceObject></GraphML>
