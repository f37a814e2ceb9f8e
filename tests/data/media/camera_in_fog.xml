<scene version="3.0.0">
    <!-- The camera inside homogeneous fog: a big invisible (null) sphere holds the fog,
         the camera, a floor, a diffuse sphere and a small area light. The shapes inside
         declare no media: reflecting off them keeps the walk in the fog, as in Mitsuba 3.
         Written for Weld's tests after Mitsuba 3's documentation. -->
    <default name="spp" value="64"/>
    <default name="max_depth" value="12"/>
    <default name="res" value="48"/>

    <integrator type="volpathmis">
        <integer name="max_depth" value="$max_depth"/>
        <integer name="rr_depth" value="5"/>
    </integrator>

    <medium type="homogeneous" id="fog">
        <float name="sigma_t" value="0.25"/>
        <rgb name="albedo" value="0.9, 0.9, 0.9"/>
        <phase type="hg"><float name="g" value="0.2"/></phase>
    </medium>

    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, 0.5, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
        <ref id="fog"/>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="sphere">
        <float name="radius" value="6"/>
        <bsdf type="null"/>
        <ref name="interior" id="fog"/>
    </shape>

    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/><translate y="-1"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.6"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.4" y="-0.6" z="0"/>
        <float name="radius" value="0.4"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.3, 0.7"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.3"/><rotate x="1" angle="90"/><translate x="0.5" y="1"/></transform>
        <emitter type="area"><rgb name="radiance" value="15"/></emitter>
    </shape>
</scene>
