<scene version="3.0.0">
  <!-- A box corner lit by a small rectangle emitting a 3000 K black body (Mitsuba 3's
       spectral syntax), and a second one at 6500 K in the older <blackbody> tag. -->
  <integrator type="path"><integer name="max_depth" value="4"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="50"/>
    <transform name="to_world"><lookat origin="0, 1, 3.5" target="0, 0.6, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/></film>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><scale value="0.3"/><rotate x="1" angle="90"/><translate y="1.8"/></transform>
    <emitter type="area">
      <spectrum type="blackbody" name="radiance"><float name="temperature" value="3000"/></spectrum>
    </emitter>
  </shape>
  <shape type="sphere">
    <point name="center" x="0.6" y="1.2" z="-0.5"/>
    <float name="radius" value="0.1"/>
    <emitter type="area"><blackbody name="radiance" temperature="6500K" scale="0.1"/></emitter>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale value="2"/><rotate x="1" angle="-90"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale value="2"/><translate z="-1"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.5, 0.4"/></bsdf>
  </shape>
  <shape type="sphere">
    <point name="center" x="-0.3" y="0.4" z="0"/>
    <float name="radius" value="0.4"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.8"/></bsdf>
  </shape>
</scene>
