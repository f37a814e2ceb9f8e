<scene version="3.0.0">
  <!-- Four instances of one shape group (a cube, a sphere, a tilted rectangle); flattened.xml holds the same shapes copied per instance -->
  <integrator type="path"><integer name="max_depth" value="5"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="45"/>
    <transform name="to_world"><lookat origin="0, -6, 3.2" target="0, 0, 0.6" up="0, 0, 1"/></transform>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film>
  </sensor>
  <bsdf type="diffuse" id="grey"><rgb name="reflectance" value="0.6, 0.6, 0.6"/></bsdf>
  <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.8, 0.2, 0.1"/></bsdf>
  <bsdf type="diffuse" id="green"><rgb name="reflectance" value="0.2, 0.7, 0.3"/></bsdf>
  <shape type="rectangle"><transform name="to_world"><scale value="4"/></transform><ref id="grey"/></shape>
  <shape type="rectangle">
    <transform name="to_world"><rotate x="1" angle="180"/><scale value="0.8"/><translate z="4"/></transform>
    <emitter type="area"><rgb name="radiance" value="12, 11, 10"/></emitter>
  </shape>
  <emitter type="constant"><rgb name="radiance" value="0.2, 0.25, 0.3"/></emitter>
  <shape type="shapegroup" id="thing">
    <shape type="cube"><transform name="to_world"><scale x="0.3" y="0.4" z="0.3"/><rotate z="1" angle="15"/><translate z="0.32"/></transform><ref id="red"/></shape>
    <shape type="sphere"><point name="center" x="0.1" y="0" z="0.85"/><float name="radius" value="0.25"/><ref id="green"/></shape>
    <shape type="rectangle"><transform name="to_world"><scale value="0.35"/><rotate x="1" angle="70"/><translate x="0.5" y="-0.2" z="0.4"/></transform><ref id="red"/></shape>
  </shape>
  <shape type="instance"><ref id="thing"/><transform name="to_world"><translate x="-1.4" y="0.2"/></transform></shape>
  <shape type="instance"><ref id="thing"/><transform name="to_world"><rotate z="1" angle="40"/><scale value="1.3"/><translate x="0" y="1.0"/></transform></shape>
  <shape type="instance"><ref id="thing"/><transform name="to_world"><scale x="-1" y="1" z="1"/><rotate z="1" angle="-25"/><translate x="1.4" y="-0.4"/></transform></shape>
  <shape type="instance"><ref id="thing"/><transform name="to_world"><rotate x="1" angle="20"/><scale value="0.6"/><translate x="0.1" y="-1.4" z="0.2"/></transform></shape>
</scene>
