<!-- Open cylinders (Mitsuba 3's `cylinder`, no caps): a two-sided upright tube that the
     area light shines into, and a tube lying on the floor placed by p0, p1 and to_world,
     with flip_normals (its inside is its front). Used by tests/camera_shapes.rs: pt, bpt
     and vcm must agree. -->
<scene version="3.0.0">
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 2, -4" target="0, 0.4, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="32"/>
            <integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7"/></bsdf>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="4"/><rotate x="1" angle="-90"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="cylinder">
        <point name="p0" value="-0.7, 0, 0.3"/>
        <point name="p1" value="-0.7, 1.2, 0.3"/>
        <float name="radius" value="0.4"/>
        <bsdf type="twosided">
            <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.2, 0.1"/></bsdf>
        </bsdf>
    </shape>
    <shape type="cylinder">
        <point name="p0" value="0, 0, -0.5"/>
        <point name="p1" value="0, 0, 0.5"/>
        <float name="radius" value="0.5"/>
        <boolean name="flip_normals" value="true"/>
        <transform name="to_world">
            <scale value="0.6"/><rotate y="1" angle="30"/><translate x="0.8" y="0.3" z="-0.3"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.1, 0.2, 0.7"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.8"/><rotate x="1" angle="90"/><translate y="3"/>
        </transform>
        <emitter type="area"><rgb name="radiance" value="6"/></emitter>
    </shape>
    <emitter type="point">
        <point name="position" value="2.5, 2, -2"/>
        <rgb name="intensity" value="6"/>
    </emitter>
</scene>
